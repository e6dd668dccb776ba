"""Driving the walk engine with velocities: a schedule of (vx, vy, yaw) segments with ramps, a random
joystick schedule (the standard test of a command-conditioned walk), or a goal pose to walk to.

    "0:0.2,0,0 4:0.1,0.1,0.5~1 9:0,0,0"     TIME:VX,VY,YAW[~RAMP_S], m/s, m/s, rad/s from the start

Each is a `Controller` around the engine (`control.walk.WalkEngine`), so the same objects run in
the simulation, behind naoqi-sim's ALMotion and on the robot. A ramp goes linearly from the
previous command to the segment's over RAMP_S; the engine slews any change within its `accel` on top.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from gaitgen.control.timeline import EpisodeConfig
from gaitgen.control.walk import WalkEngine
from gaitgen.errors import UsageError
from gaitgen.gaits.command import CommandBox
from gaitgen.options import MAX_SECONDS
from gaitgen.results import Result
from gaitgen.sensing.keys import ODOMETRY_KEYS
from gaitgen.sensing.posture import heading_track
from gaitgen.sim.engine import closed_loop
from gaitgen.sim.task import Task
from gaitgen.sim.tracking import measured, windows
from gaitgen.sim.trajectories import Trajectories

ENGINE_RESULT = "walk"  # the shipped walk engine (src/gaitgen/gaits/results/walk.json)
_TOKEN = re.compile(r"^(?P<at>[^:\s]+):(?P<c>[^:~\s]+,[^:~\s]+,[^:~\s]+)(?:~(?P<ramp>[^:~\s]+))?$")
ARRIVED_M, ARRIVED_RAD = 0.05, 0.05  # the goal planner stops within this of the goal
CLOSE_M, CLOSE_RAD, STALL_S = 0.10, 0.10, 3.0  # within this and no closer for STALL_S: as close as it gets, stop
MIN_SPEED = (0.06, 0.25)  # m/s, rad/s: the slowest approach it commands (slower, the engine barely steps)
GAIN = np.array([1.2, 1.2, 1.5])  # 1/s: the goal planner's command per unit of error (m, m, rad)


@dataclass(frozen=True)
class VelocitySegment:
    at: float  # s from the start
    command: tuple[float, float, float]  # vx m/s, vy m/s, yaw rad/s
    ramp_s: float = 0.0


def is_velocity_schedule(text: str) -> bool:
    return any("," in token for token in text.split())


def read_velocities(text: str, box: CommandBox | None = None) -> tuple[VelocitySegment, ...]:
    """A velocity schedule from its string form; each command checked against `box` when given."""
    segments = []
    for token in text.split():
        match = _TOKEN.match(token)
        if match is None:
            raise UsageError(f"schedule: {token!r} is not TIME:VX,VY,YAW or TIME:VX,VY,YAW~RAMP (e.g. 0:0.2,0,0 5:0,0,0.5~1)")
        try:
            at = float(match["at"])
            command = tuple(float(v) for v in match["c"].split(","))
            ramp = float(match["ramp"] or 0.0)
        except ValueError:
            raise UsageError(f"schedule: {token!r}: not numbers") from None
        if not (np.isfinite([at, ramp]).all() and 0 <= at <= MAX_SECONDS and ramp >= 0):
            raise UsageError(f"schedule: {token!r}: time and ramp must be finite, >= 0 (time at most {MAX_SECONDS:g} s)")
        if not np.isfinite(command).all():
            raise UsageError(f"schedule: {token!r}: vx, vy and yaw must be finite numbers")
        if box is not None:
            box.check(command, f"schedule: {token!r}")
        segments.append(VelocitySegment(at, command, ramp))
    if not segments or segments[0].at != 0:
        raise UsageError("schedule: the first segment must start at 0")
    for before, after in zip(segments, segments[1:]):
        if not after.at > before.at:
            raise UsageError(f"schedule: times must increase ({after.at:g} s comes after {before.at:g} s)")
        if after.ramp_s > 0 and before.at + 1e-9 > after.at:
            raise UsageError(f"schedule: the ramp at {after.at:g} s starts before the segment before it")
    return tuple(segments)


def random_schedules(box: CommandBox, count: int, seconds: float, seed: int) -> list[tuple[VelocitySegment, ...]]:
    """`count` joystick-like schedules: a new command every 2-4 s, uniform in the box's inscribed
    ellipsoid (a stop now and then, as the box's `idle` share), schedule k drawn from (seed, k)."""
    out = []
    for k in range(count):
        drawn = box.schedule(seconds, np.random.default_rng([seed, k]))
        out.append(tuple(VelocitySegment(s[0], tuple(s[1:])) for s in drawn))
    return out


def commanded(segments: tuple[VelocitySegment, ...], times: np.ndarray) -> np.ndarray:
    """What a schedule asks for at each time (len(times), 3), ramps included."""
    out = np.zeros((len(times), 3))
    previous = np.zeros(3)
    for k, segment in enumerate(segments):
        end = segments[k + 1].at if k + 1 < len(segments) else np.inf
        inside = (times >= segment.at) & (times < end)
        target = np.asarray(segment.command)
        share = np.clip((times[inside] - segment.at) / segment.ramp_s, 0.0, 1.0) if segment.ramp_s > 0 else 1.0
        out[inside] = previous + np.asarray(share).reshape(-1, 1) * (target - previous)
        previous = target
    return out


class Joystick:
    """The engine on one velocity schedule a row: a `Controller`."""

    def __init__(self, engine: WalkEngine, schedules: list[tuple[VelocitySegment, ...]], ticks: int) -> None:
        self.engine, self.rows, self.keys = engine, engine.rows, engine.keys
        dt = engine.robot.biped.physics.control_period
        self.plan = np.stack([commanded(s, np.arange(ticks) * dt) for s in schedules], axis=1)  # (ticks, rows, 3)
        for row in range(self.rows):
            for c in np.unique(self.plan[:, row], axis=0):
                engine.box.check(c)

    def __call__(self, tick: int, readings: np.ndarray | None) -> np.ndarray:
        wanted = self.plan[min(tick, len(self.plan) - 1)]
        if tick == 0 or not np.array_equal(wanted, self.plan[max(tick - 1, 0)]):
            for row in range(self.rows):
                self.engine.command(wanted[row], row)
        return self.engine(tick, readings)

    def stop(self) -> float:
        return self.engine.stop()


class GoalPlanner:
    """Walk to a pose (x, y, theta) relative to the start, as a walk engine's path planner does: far
    from the goal, turn to face it and walk forward (the engine's fastest direction, side-stepping
    only what is left over); near it, an omnidirectional approach that turns to the goal's heading.
    Once inside NEAR_M it keeps that approach until pushed out past NEAR_M + BLEND_M: otherwise an
    engine whose side-step drifts is turned toward the bearing of a goal beside it, drifts again,
    and never arrives (seen on an evolved engine; turning to face a goal 20 cm away helps no one).
    Each tick the command is GAIN x that error in the robot's frame, clipped to the box and scaled
    onto its ellipsoid, until within ARRIVED_M and ARRIVED_RAD (or within CLOSE_M and CLOSE_RAD
    without coming closer for STALL_S); then (0, 0, 0), and the engine stops. The pose comes in as
    readings (ODOMETRY_KEYS: the simulation's torso pose; ALMotion's odometry on the robot)."""

    rows = 1
    NEAR_M, BLEND_M = 0.25, 0.5  # facing the goal beyond NEAR + BLEND, its heading within NEAR

    def __init__(self, engine: WalkEngine, goal, start=(0.0, 0.0, 0.0)) -> None:
        self.engine = engine
        self.keys = engine.keys + ODOMETRY_KEYS
        self.goal, self.start = np.asarray(goal, dtype=float), np.asarray(start, dtype=float)
        self.arrived_tick: int | None = None
        self._best, self._best_tick = np.inf, 0  # the closest it came (m, a radian worth ARRIVED_M / ARRIVED_RAD), when
        self._near = False  # inside NEAR_M once: the omnidirectional approach until pushed out past NEAR_M + BLEND_M

    def wanted(self, error: np.ndarray) -> np.ndarray:
        """The command for an error (forward m, left m, turn rad) in the robot's frame."""
        distance = float(np.hypot(*error[:2]))
        self._near = distance < self.NEAR_M or (self._near and distance < self.NEAR_M + self.BLEND_M)
        far = 0.0 if self._near else float(np.clip((distance - self.NEAR_M) / self.BLEND_M, 0.0, 1.0))
        bearing = float(np.arctan2(error[1], error[0]))
        turn = far * bearing + (1.0 - far) * error[2]
        ahead = max(float(np.cos(bearing)), 0.0) if far > 0 else 1.0
        command = GAIN * np.array([error[0] * ahead, error[1] * (1.0 - 0.7 * far), turn])
        linear, angular = float(np.hypot(*command[:2])), abs(float(command[2]))
        if distance >= ARRIVED_M and linear < MIN_SPEED[0]:  # a crawl the engine would take for a stop
            command[:2] *= MIN_SPEED[0] / max(linear, 1e-9)
        if abs(error[2]) >= ARRIVED_RAD and far == 0 and angular < MIN_SPEED[1]:
            command[2] *= MIN_SPEED[1] / max(angular, 1e-9)
        box = self.engine.box
        return box.limit(np.clip(command, box.low, box.high))

    def error(self, pose: np.ndarray) -> np.ndarray:
        """The goal in the robot's frame: (forward m, left m, turn rad)."""
        c, s = np.cos(self.start[2]), np.sin(self.start[2])
        goal_world = self.start[:2] + np.array([c * self.goal[0] - s * self.goal[1], s * self.goal[0] + c * self.goal[1]])
        d = goal_world - pose[:2]
        ch, sh = np.cos(pose[2]), np.sin(pose[2])
        turn = np.angle(np.exp(1j * (self.start[2] + self.goal[2] - pose[2])))
        return np.array([ch * d[0] + sh * d[1], -sh * d[0] + ch * d[1], turn])

    def next_command(self, tick: int, pose) -> np.ndarray:
        """The command for the robot at `pose` (x, y, heading) on tick `tick`: (0, 0, 0) from arrival on."""
        error = self.error(np.asarray(pose, dtype=float))
        distance = float(np.hypot(*error[:2])) + abs(float(error[2])) * ARRIVED_M / ARRIVED_RAD
        if distance < self._best - 0.01:
            self._best, self._best_tick = distance, tick
        close = np.hypot(*error[:2]) < CLOSE_M and abs(error[2]) < CLOSE_RAD
        stalled = close and (tick - self._best_tick) * self.engine.robot.biped.physics.control_period > STALL_S
        if self.arrived_tick is None and ((np.hypot(*error[:2]) < ARRIVED_M and abs(error[2]) < ARRIVED_RAD) or stalled):
            self.arrived_tick = tick
        return np.zeros(3) if self.arrived_tick is not None else self.wanted(error)

    def __call__(self, tick: int, readings: np.ndarray | None) -> np.ndarray:
        own, pose = readings[:, : len(self.engine.keys)], readings[0, len(self.engine.keys) :]
        self.engine.command(self.next_command(tick, pose))
        return self.engine(tick, own if self.engine.keys else None)

    def stop(self) -> float:
        return self.engine.stop()


# --- runs and what they measured ----------------------------------------------------------------

def engine_of(result: Result, rows: int, seconds: float) -> tuple[WalkEngine, EpisodeConfig]:
    """The result's walk engine for `rows` robots over `seconds` from the stand pose (it fades its
    stepping in itself), or a one-line error for a result that is not a walk engine."""
    if result.gait.command is None:
        raise UsageError(f"result {result.name}: gait {result.gait.name} has no [command] box: not a walk engine "
                         f"(velocity schedules need one, e.g. the shipped {ENGINE_RESULT})")
    config = EpisodeConfig(episode_s=seconds, settle_s=0.0)
    return result.controller(result.robot, config, rows), config


def run_schedules(result: Result, schedules: list[tuple[VelocitySegment, ...]], seconds: float,
                  keep_qpos: bool = False, workers: int = 2) -> Trajectories:
    """Every schedule at once, one row each, in the batched closed loop."""
    engine, config = engine_of(result, len(schedules), seconds)
    joystick = Joystick(engine, schedules, config.ticks(result.robot))
    return closed_loop(result.robot, joystick, config, Task.of(result.robot), workers, keep_qpos)


def segment_table(traj: Trajectories, schedules: list[tuple[VelocitySegment, ...]], seconds: float,
                  last_s: float = 1.0) -> list[dict]:
    """One row a segment of each schedule: commanded against measured (vx, vy, yaw) over its last
    `last_s` (null where the robot was down by then)."""
    rows = []
    for k, schedule in enumerate(schedules):
        plan = tuple((s.at, *s.command) for s in schedule)
        spans = windows(plan, seconds, -last_s)
        velocity, standing = measured(traj.rows(np.array([k])), spans)
        for w, (index, start, end) in enumerate(spans):
            got = [round(float(v), 4) if standing[0, w] else None for v in velocity[0, w]]
            rows.append({"schedule": k, "t0": schedule[index].at, "t1": round(end, 6), "command": list(schedule[index].command),
                         "vx": got[0], "vy": got[1], "yaw_rate": got[2]})
    return rows


def rms(table: list[dict]) -> dict[str, float | None]:
    """RMS of measured - commanded per axis over the segments the robot stood through."""
    out = {}
    for axis, key in enumerate(("vx", "vy", "yaw_rate")):
        errors = [row[key] - row["command"][axis] for row in table if row[key] is not None]
        out["rms_" + ("yaw" if key == "yaw_rate" else key)] = round(float(np.sqrt(np.mean(np.square(errors)))), 4) if errors else None
    return out


def goto(result: Result, goal, seconds: float, keep_qpos: bool = False) -> dict:
    """Walk to `goal` (x m, y m, theta rad, relative to the start); where it ended and when it arrived."""
    engine, config = engine_of(result, 1, seconds)
    planner = GoalPlanner(engine, goal)
    traj = closed_loop(result.robot, planner, config, Task.of(result.robot), 1, keep_qpos)
    fell = bool(traj.fall_step[0] >= 0)
    last = int(traj.fall_step[0]) if fell else traj.torso.shape[1] - 1
    pose = traj.torso[0, last]
    yaw = float(heading_track(traj.start[3:7], traj.torso[0, : last + 1, 3:7])[-1])
    error = planner.error(np.array([pose[0], pose[1], yaw]))
    arrived = None if planner.arrived_tick is None else round(planner.arrived_tick * result.robot.biped.physics.control_period, 3)
    return {"goal": [float(v) for v in goal], "fell": fell, "error_m": round(float(np.hypot(*error[:2])), 4),
            "error_rad": round(float(abs(error[2])), 4), "seconds": arrived, "end_pose": [round(float(pose[0]), 4),
            round(float(pose[1]), 4), round(yaw, 4)], "traj": traj}
