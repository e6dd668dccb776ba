"""What a deploy will send, computed and checked before anything moves.

The open-loop command sequence of the whole run (`Result.commands`: the CPG through
`CommandShaper`, the same path as simulation) for the gait's settle plus --seconds. It is refused
(one line, exit 2) if
- any command would be *clipped*: the CPG's own target (blended in over the settle, before the
  shaper's clip) leaves a joint's range. The simulation would clip it silently and still walk, but
  on the robot that is a motor driven into its end stop for as long as the gait lasts, so it is
  refused rather than sent clipped;
- a command falls outside the range or steps more than max speed x 10 ms in one tick (the
  shaper makes this impossible: checked all the same, it is what the robot would refuse).
Slew limiting (a CPG faster than a motor) is not refused: the robot's motion interpolation slews
the same way and the gait was evolved with it.

A gait with a [sprint] table runs on its tau schedule over the plan's seconds (`plan.config`,
`Result.episode`): the plan's commands and checks are made on it, and so is the live CPG of a
deploy (`Result.controller`).

A closed-loop gait (a [feedback] table) is planned and checked on its open-loop part, the CPG
without its feedback: what its sensors will add (the contact pull, the reflex offsets) is only
known live. Its `feedback_keys` are the ALMemory keys its feedback reads (`control.gait.reading_keys`); `sent_joints` the joints a
deploy commands each tick (the gait's, then those only its reflexes move).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from gaitgen.control.gait import open_loop_commands, reading_keys
from gaitgen.control.shaping import cpg_targets
from gaitgen.control.timeline import EpisodeConfig, blend_weight
from gaitgen.errors import UsageError
from gaitgen.results import Result
from gaitgen.robots import RobotModel

SLACK = 1e-9


@dataclass(frozen=True)
class Plan:
    robot: RobotModel
    result: Result
    seconds: float
    config: EpisodeConfig
    commands: np.ndarray  # (ticks, nu): every servo command of the run, tick by tick
    joints: tuple[str, ...]  # the gait's joints (the robot's names), the ones sent every tick
    joint_ids: np.ndarray

    @property
    def dt(self) -> float:
        return self.robot.biped.physics.control_period

    @property
    def stand(self) -> np.ndarray:
        """The first command: the gait's stand pose, every actuated joint."""
        return self.commands[0]

    def summary(self) -> dict[str, Any]:
        robot, ids = self.robot, self.joint_ids
        first = self.commands[: int(round(1.0 / self.dt)), ids]
        return {
            "gait": self.result.gait.name, "result": str(self.result.path), "seconds": self.seconds,
            "settle_s": self.config.settle_s, "ticks": len(self.commands), "tick_s": self.dt,
            "tau_factors": list(self.config.tau_factors),
            "joints": list(self.joints),
            "ranges": {j: [float(robot.ctrl_low[i]), float(robot.ctrl_high[i])] for j, i in zip(self.joints, ids)},
            "command_span": {j: [float(self.commands[:, i].min()), float(self.commands[:, i].max())]
                             for j, i in zip(self.joints, ids)},
            "stand_pose": dict(zip(robot.joint_names, self.stand.tolist())),
            "first_second": [[round(float(v), 5) for v in row] for row in first],
            "closed_loop": self.result.gait.closed_loop, "feedback_keys": list(reading_keys(self.result.gait)),
        }


def make_plan(robot: RobotModel, result: Result, seconds: float) -> Plan:
    config = result.episode(seconds)
    ids = result.joint_ids(robot)
    commands = result.commands(robot, config) if not result.gait.closed_loop else \
        open_loop_commands(robot, ids, result.cpg(), config)[0]  # the feedback's part is only known live
    check_stream(robot, _wanted(robot, result, config, ids), commands, [(0, str(result.path))], -config.settle_s)
    return Plan(robot, result, seconds, config, commands, tuple(robot.biped.resolve(j) for j in result.gait.joints), ids)


def sent_joints(gait, robot: RobotModel) -> tuple[str, ...]:
    """The joints a deploy commands every tick, under the robot's own names (ALMotion knows no roles):
    the gait's, then the ones only its reflexes move."""
    named = [*gait.joints, *(j for reflex in gait.reflexes for j in reflex.joints)]
    return tuple(dict.fromkeys(robot.biped.resolve(j) for j in named))


def check_stream(robot: RobotModel, wanted: np.ndarray, commands: np.ndarray, spans: Sequence[tuple[int, str]],
                 t0_s: float = 0.0) -> None:
    """The one refusal of every path to the robot (a result's plan, a drive schedule's stream), run on the
    whole planned stream before anything is sent, so no path can skip it.

    `wanted` (ticks, nu) is what the CPG asks for (the shaper's input: settle blend, before the clip),
    `commands` (ticks, nu) what would be sent; `spans` [(first tick, who sends from there)] name the
    sender in the message, `t0_s` is when tick 0 is (a result: -settle). One UsageError line."""
    dt = robot.biped.physics.control_period
    low, high = robot.ctrl_low, robot.ctrl_high
    bad = (wanted < low - SLACK) | (wanted > high + SLACK)
    if bad.any():
        tick, i = (int(v) for v in np.argwhere(bad)[0])
        begin, end, who = _span(spans, tick, len(wanted))
        column = wanted[begin:end, i]
        worst = column.min() if wanted[tick, i] < low[i] else column.max()
        raise UsageError(f"{who}: the gait sends {robot.joint_names[i]} to {worst:.3f} rad, outside its range "
                         f"[{low[i]:.4f}, {high[i]:.4f}] (first at t = {tick * dt + t0_s:.2f} s); "
                         f"refused: the robot would hold it against its end stop")
    outside = (commands < low - SLACK) | (commands > high + SLACK)
    steps = np.abs(np.diff(np.vstack([robot.stand_ctrl, commands]), axis=0))
    fast = steps > robot.max_speed * dt + SLACK
    for bad, what in ((outside, "outside its range"), (fast, "faster than its max speed")):
        if bad.any():
            tick, i = (int(v) for v in np.argwhere(bad)[0])
            who = _span(spans, tick, len(commands))[2]
            raise UsageError(f"{who}: command {tick} moves {robot.joint_names[i]} {what}; refused")


def _span(spans: Sequence[tuple[int, str]], tick: int, ticks: int) -> tuple[int, int, str]:
    """The span holding `tick`: its first tick, the next span's first (or `ticks`) and its sender."""
    starts = [start for start, _ in spans] + [ticks]
    k = max(n for n, start in enumerate(starts[:-1]) if start <= tick)
    return starts[k], starts[k + 1], spans[k][1]


def _wanted(robot: RobotModel, result: Result, config: EpisodeConfig, ids: np.ndarray) -> np.ndarray:
    """What the CPG asks for each tick, (ticks, nu): the stand pose blended into its targets over the
    settle, before the shaper's clip (`CommandShaper`'s own input)."""
    ticks, dt = config.ticks(robot), robot.biped.physics.control_period
    targets = cpg_targets(result.cpg(), config, robot)[0]  # (ticks, joints), not clipped
    weight = np.array([blend_weight(k * dt, config.settle_s) for k in range(ticks)])[:, None]
    wanted = np.tile(robot.stand_ctrl, (ticks, 1))
    wanted[:, ids] = robot.stand_ctrl[ids] + weight * (targets - robot.stand_ctrl[ids])
    return wanted


def print_plan(plan: Plan) -> None:
    s = plan.summary()
    print(f"plan for {s['gait']} ({s['result']}): {s['settle_s']:g} s settle + {s['seconds']:g} s, "
          f"{s['ticks']} ticks of {s['tick_s'] * 1000:g} ms; all commands within range and speed")
    if s["tau_factors"]:
        print("the CPG's tau x " + ", ".join(f"{f:.3g}" for f in s["tau_factors"]) + " of its gene in equal segments "
              "after the settle (the gait's [sprint] table)")
    if s["closed_loop"]:
        short = [k.removeprefix("Device/SubDeviceList/").removesuffix("/Sensor/Value") for k in s["feedback_keys"]]
        extra = [j for j in sent_joints(plan.result.gait, plan.robot) if j not in s["joints"]]
        print(f"closed loop: below is only the CPG's open-loop part; live, every tick reads {', '.join(short)} "
              f"from ALMemory, and the contact pull and reflexes change the commands"
              + (f" (the reflexes also move {', '.join(extra)})" if extra else ""))
    print("then: wakeUp, the stand pose over 2 s (angleInterpolation), the CPG by setAngles each tick, "
          "a 1 s fade-out and rest")
    print(f"{'joint':<14} {'range (rad)':>18} {'commands (rad)':>18}")
    for joint in s["joints"]:
        low, high = s["ranges"][joint]
        a, b = s["command_span"][joint]
        print(f"{joint:<14} {low:>8.3f} .. {high:<7.3f} {a:>8.3f} .. {b:<7.3f}")
    print("first second of commands, every 0.1 s (--json: every tick); t_s then " + ", ".join(s["joints"]) + ":")
    for k, row in enumerate(s["first_second"]):
        if k % 10 == 0:
            print(f"{k * plan.dt:5.2f}  " + "  ".join(f"{v:+.3f}" for v in row))
