"""`gaitgen robustness`: the standard suite of perturbed worlds (`sim.worlds`) run on one result.

Every case is one episode of the result's gait — its settle, then `seconds` — in one world; its
outcome is whether the robot fell within those seconds and how far it got along the gait's
target. The cases:

- **pushes**: impulses of 0.5-3 N s on the torso in 8 directions relative to the target (`front`
  points along it: a push from behind), each at 4 phases of the gait: `PUSH_AT_S` after the
  settle plus 0, 1/4, 1/2 and 3/4 of the CPG's period. A direction's tolerance is the largest
  impulse survived at all four phases, every smaller one survived too.
- **bumps**: a seeded field of boxes (sides 1-4 cm, heights from half the maximum to the maximum)
  along the path, maximum 0.5-2 cm; **slopes** of 1-4 degrees up, down and sideways (the floor
  rising to the left or to the right); **friction** x0.6-1.4, **mass** +-15 %, **servo gain**
  +-30 % and extra **delay** of 10 and 20 ms.
- **perturbed starts**: the stand pose's joint angles + N(0, sigma) for sigma 1e-9, 1e-6 and
  1e-4 rad, `START_DRAWS` draws each, the last of each keeping the solver's warm start
  (`sim.trials`): a walk that falls here is a knife edge, whatever else it survives.

The pushes and delays share the nominal model; the other cases need a model each. In open loop
they run as one batch per model structure and push tick, a closed loop's all as one batch
(`sim.in_worlds.simulate`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from gaitgen.errors import UsageError
from gaitgen.plotting import pyplot, save_png
from gaitgen.results import Result
from gaitgen.schemas import did_you_mean
from gaitgen.sensing.posture import LEANS, lean_direction
from gaitgen.sim.in_worlds import simulate
from gaitgen.sim.trajectories import Trajectories
from gaitgen.sim.trials import trial_worlds
from gaitgen.sim.worlds import BumpField, Push, World
from gaitgen.storage import write_table

PUSH_NS = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0)
DIRECTIONS = {"front": 0, "front-left": 45, "left": 90, "back-left": 135, "back": 180, "back-right": -135,
              "right": -90, "front-right": -45}  # degrees from the target, counter-clockwise
PHASES = 4
PUSH_AT_S = 2.0  # after the settle (or a third of a shorter episode): the gait is under way
BUMP_M = (0.005, 0.01, 0.015, 0.02)
BUMP_DENSITY = 40.0  # boxes per square metre
BUMP_SEED = 1
CROSSED_SHARE = 0.5  # a bump field is crossed by a case that walks this share of the nominal distance
SLOPE_DEG = (1.0, 2.0, 3.0, 4.0)
SLOPES = {"up": 0, "down": 180, "left": 90, "right": -90}  # where the floor rises, degrees from the target
FRICTION = (0.6, 0.8, 1.2, 1.4)
MASS = (0.85, 0.925, 1.075, 1.15)
GAIN = (0.7, 0.85, 1.15, 1.3)
DELAY_MS = (10, 20)
START_SIGMA_RAD = (1e-9, 1e-6, 1e-4)
START_DRAWS = 4
START_SEED = 1


@dataclass(frozen=True)
class Case:
    name: str
    group: str  # nominal, push, bump, slope, friction, mass, servo_gain, delay, start
    value: float  # N s, m, degrees, scale, ms or rad
    world: World
    direction: str = ""
    phase: int = -1


def target_heading(result: Result) -> float:
    target = result.gait.target
    return float(np.arctan2(target[1], target[0]))


def push_times(result: Result, seconds: float) -> list[float]:
    """The push times (s after the settle) of the 4 phases: a quarter period apart."""
    tau = result.data.get("parameters", {}).get("tau")
    period = 2 * np.pi * float(tau) if tau else 0.5
    start = min(PUSH_AT_S, seconds / 3)
    return [start + k * period / PHASES for k in range(PHASES)]


def suite(result: Result, seconds: float) -> list[Case]:
    """Every case of the standard suite, the nominal world first."""
    psi = target_heading(result)
    cases = [Case("nominal", "nominal", 0.0, World())]
    for k, at in enumerate(push_times(result, seconds)):
        for direction, degrees in DIRECTIONS.items():
            for impulse in PUSH_NS:
                world = World(push=Push(at, impulse, psi + np.radians(degrees)))
                cases.append(Case(f"push/{direction}/{impulse:g}Ns/phase{k}", "push", impulse, world, direction, k))
    length, width = 0.3 * seconds + 0.5, 0.6
    count = int(round(BUMP_DENSITY * length * width))
    for height in BUMP_M:
        field = BumpField(count, height, length, width, direction_rad=psi, seed=BUMP_SEED)
        cases.append(Case(f"bump/{height * 100:g}cm", "bump", height, World(bumps=field)))
    for side, degrees in SLOPES.items():
        for slope in SLOPE_DEG:
            world = World(slope_deg=slope, slope_direction_rad=psi + np.radians(degrees))
            cases.append(Case(f"slope/{side}/{slope:g}deg", "slope", slope, world, side))
    for scale in FRICTION:
        cases.append(Case(f"friction/x{scale:g}", "friction", scale, World(friction_scale=scale)))
    for scale in MASS:
        cases.append(Case(f"mass/{(scale - 1) * 100:+g}%", "mass", scale, World(mass_scale=scale)))
    for scale in GAIN:
        cases.append(Case(f"servo_gain/{(scale - 1) * 100:+g}%", "servo_gain", scale, World(servo_gain_scale=scale)))
    period_ms = result.robot.biped.physics.control_period * 1000
    for ms in DELAY_MS:
        cases.append(Case(f"delay/{ms:g}ms", "delay", ms, World(delay_ticks=int(round(ms / period_ms)))))
    for k, sigma in enumerate(START_SIGMA_RAD):
        for draw, world in enumerate(trial_worlds(START_DRAWS, [START_SEED, k], sigma)):
            warm = "-warm" if world.warm_start else ""
            cases.append(Case(f"start/{sigma:g}rad/{draw}{warm}", "start", sigma, world))
    return cases


def select(cases: list[Case], name: str) -> list[Case]:
    """The cases `name` names: one by its full name (`bump/1.5cm`), or all under a part of it
    (`bump`, `push/back`); the nominal case first whatever is named, so a distance can be compared."""
    stem = name.rstrip("/")
    chosen = [c for c in cases if c.name == stem or c.name.startswith(stem + "/")]
    if not chosen:
        groups = sorted({c.name.split("/")[0] for c in cases})
        raise UsageError(f"--case {name}: no case of the suite is named so{did_you_mean(stem, [c.name for c in cases])}"
                         f" (the groups: {', '.join(groups)})")
    return chosen if chosen[0] is cases[0] else [cases[0], *chosen]


def run_cases(result: Result, cases: list[Case], seconds: float, workers: int = 2,
              keep_qpos: bool = False) -> tuple[list[dict], Trajectories]:
    """Each case's outcome (name, group, value, direction, phase, fell, fall_time_s, distance_m,
    drift_m, failure, fell_to: which way the torso leaned as it fell), and the trajectories
    (`steps_simulated`; with `keep_qpos` every step's qpos, for a video). `result` may be a trained
    policy (`envs.policy`)."""
    robot = result.robot
    config, task = result.episode(seconds, result.walk_command), result.task(robot)
    worlds = [case.world for case in cases]
    if result.closed_loop:
        traj = simulate(robot, worlds, config, task, workers=workers, keep_qpos=keep_qpos,
                        controllers=lambda rows: result.controller(robot, config, len(rows)))
    else:
        traj = simulate(robot, worlds, config, task, commands=result.commands(robot, config), workers=workers,
                        keep_qpos=keep_qpos)
    metrics = task.score(traj)
    rows = []
    for i, case in enumerate(cases):
        row = metrics.row(i)
        pose = traj.torso[i, traj.fall_step[i], 3:7] if row["fell"] else None  # the torso as it fell
        rows.append({"name": case.name, "group": case.group, "value": case.value, "direction": case.direction,
                     "phase": case.phase, "fell": row["fell"] or row["failure"] is not None,
                     "fall_time_s": row["fall_time_s"], "distance_m": row["distance_m"], "drift_m": row["drift_m"],
                     "failure": row["failure"],
                     "fell_to": lean_direction(pose) if pose is not None and np.isfinite(pose).all() else None})
    return rows, traj


def _reach(rows: list[dict], values, short_of_m: float | None = None) -> float:
    """The largest of `values` (mildest first) reached before the first case that fell (0: none), or,
    with `short_of_m`, that fell or went less far than that."""
    reached = 0.0
    for value in values:
        if any(r["fell"] or (short_of_m is not None and r["distance_m"] < short_of_m)
               for r in rows if r["value"] == value):
            break
        reached = value
    return reached


def summarise(result: Result, rows: list[dict], seconds: float) -> dict:
    """The suite's figures: survived / total, push tolerance by direction, bump, slope, the ranges."""
    def group(name: str, direction: str | None = None) -> list[dict]:
        return [r for r in rows if r["group"] == name and (direction is None or r["direction"] == direction)]

    def band(name: str, values) -> list[float]:  # the survived range around the nominal 1
        low = [v for v in sorted(values, reverse=True) if v < 1]
        high = [v for v in sorted(values) if v > 1]
        return [_reach(group(name), low) or 1.0, _reach(group(name), high) or 1.0]

    slopes = {side: _reach(group("slope", side), SLOPE_DEG) for side in SLOPES}
    return {
        "name": result.name, "gait": result.gait.name, "seconds": seconds,
        "survived": sum(not r["fell"] for r in rows), "total": len(rows),
        "nominal_distance_m": rows[0]["distance_m"], "nominal_fell": rows[0]["fell"],
        "push_times_s": push_times(result, seconds),
        "max_push_Ns": {d: _reach(group("push", d), PUSH_NS) for d in DIRECTIONS},
        "max_bump_m": _reach(group("bump"), BUMP_M),
        # a robot that stops in front of the field does not fall: crossed asks for half the nominal distance
        "max_bump_crossed_m": _reach(group("bump"), BUMP_M, CROSSED_SHARE * rows[0]["distance_m"]),
        "max_slope_deg": {"up": slopes["up"], "down": slopes["down"], "side": min(slopes["left"], slopes["right"]),
                          "left": slopes["left"], "right": slopes["right"]},
        "friction_range": band("friction", FRICTION), "mass_range": band("mass", MASS),
        "servo_gain_range": band("servo_gain", GAIN), "max_delay_ms": _reach(group("delay"), DELAY_MS),
        "perturbed_starts": {"survived": sum(not r["fell"] for r in group("start")), "total": len(group("start")),
                             "sigma_rad": list(START_SIGMA_RAD)},
        "falls_to": {way: sum(r.get("fell_to") == way for r in rows) for way in LEANS},
        "cases": rows,
    }


def falls_text(falls_to: dict[str, int]) -> str:
    """A summary's `falls_to` in words ("3 forward, 8 backward"), "none" without a fall."""
    return ", ".join(f"{n} {way}" for way, n in falls_to.items() if n) or "none"


def robustness(result: Result, seconds: float, workers: int = 2) -> dict:
    """Run the suite on one result: its summary (with `cases` and the wall time)."""
    started = time.perf_counter()
    cases = suite(result, seconds)
    rows, traj = run_cases(result, cases, seconds, workers)
    summary = summarise(result, rows, seconds)
    summary["steps_simulated"], summary["wall_s"] = traj.steps_simulated, time.perf_counter() - started
    return summary


CSV_COLUMNS = ("name", "group", "value", "direction", "phase", "fell", "fall_time_s", "distance_m", "drift_m", "failure",
               "fell_to")


def write_csv(path, rows: list[dict]) -> None:
    write_table(path, CSV_COLUMNS, rows)


def polar_plot(summary: dict, path) -> None:
    """Push tolerance by direction (front up, left to the left), the issue's 2 N s dashed."""
    plt = pyplot()
    fig = plt.figure(figsize=(5, 5))
    ax = fig.add_subplot(projection="polar")
    ax.set_theta_zero_location("N")
    angles = np.radians(list(DIRECTIONS.values())) % (2 * np.pi)
    values = np.array([summary["max_push_Ns"][d] for d in DIRECTIONS])
    order = np.argsort(angles)
    closed = np.append(order, order[0])
    ax.plot(angles[closed], values[closed], "o-", color="tab:blue", label="largest push survived at all 4 phases")
    ax.fill(angles[closed], values[closed], color="tab:blue", alpha=0.2)
    ring = np.linspace(0, 2 * np.pi, 100)
    ax.plot(ring, np.full_like(ring, 2.0), "--", color="tab:red", label="2 N s")
    ax.set_xticks(angles, list(DIRECTIONS))
    ax.set_thetalim(0, 2 * np.pi)
    ax.set_rlabel_position(22.5)
    ax.set_ylim(0, max(PUSH_NS))
    ax.set_title(f"push tolerance (N s), {summary['name']}", pad=18, fontsize=10)
    ax.legend(loc="lower center", bbox_to_anchor=(0.5, -0.2), fontsize=8)
    fig.tight_layout()
    save_png(fig, path)
