"""`gaitgen drive`: one simulated robot walking a schedule of commands with one CPG (`steer.Driver`).

The driver reads no simulation state, so its commands stream chunk by chunk into the evaluation
engine like any open-loop gait's (`Engine.simulate`: one robot, the fall rule of `Task.fallen`,
every physics step's torso pose kept, every qpos for a video); a run is the engine's numbers for
those commands, and it ends at a fall as a replay does.

Speeds on command: a command of SPEED_COMMANDS at @SPEED runs its gait with one knob (`KNOBS`:
its swings, or its posture leant from the stand pose to the gait's) at a scale k read off its
speed map, measured here (`speed_maps`): each knob at each k of SPEED_SCALES is a replay from the
stand pose (the gait's own CPG at that k, all of them one population in the engine), its speed
along the gait's direction in the robot's frame over the last MEASURE_S of MAP_S. The monotone
part of speed(k) below the fastest is inverted by np.interp, the knob kept is the one whose part
spans the widest range, and that range is the shipped range: a speed outside it is refused. The
maps are measured once a process, only for the commands a schedule gives a speed, rather than
stored in a file: a few seconds of simulation, deterministic, and always those of the results
shipped now (a stored map would go stale without a word whenever a result is regenerated).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from gaitgen.control.blocks import Block, SpeedMap
from gaitgen.control.gait import GaitController, command_chunks
from gaitgen.control.steer import KNOBS, STOP, Driver
from gaitgen.control.timeline import EpisodeConfig
from gaitgen.cpg import LimitCycle
from gaitgen.drive.schedule import Segment, drive_commands
from gaitgen.results import Result
from gaitgen.robots import RobotModel
from gaitgen.sensing.posture import heading_track
from gaitgen.sim.engine import Engine, closed_loop
from gaitgen.sim.task import Task
from gaitgen.sim.trajectories import Trajectories

SPEED_SCALES = np.linspace(0.2, 1.0, 8)
MAP_S, MEASURE_S = 10.0, 5.0  # each speed map run, and its last seconds its speed is measured over
LAST_S, DRIFT_S = 2.0, 5.0  # a segment's velocities over its last 2 s, a stop's drift over its last 5 s
MAP_WORKERS = 2
TICK_S = 0.01  # the plot's sampling of the sliding window


@dataclass
class DriveRun:
    segments: tuple[Segment, ...]
    seconds: float
    traj: Trajectories  # one row, settle 0: step i ends at (i + 1) x timestep
    commands: dict[str, Result]
    speeds: dict[str, SpeedMap]

    @property
    def fall_time_s(self) -> float | None:
        step = int(self.traj.fall_step[0])
        return None if step < 0 else (step + 1) * self.traj.timestep

    def ends(self) -> list[float]:
        return [s.at for s in self.segments[1:]] + [self.seconds]


class ScheduleController:
    """A Driver on its plan {tick: (command, speed)}: a `Controller` (one row) that
    `gaitgen drive` simulates and `gaitgen deploy --schedule` sends a robot."""

    rows = 1

    def __init__(self, robot: RobotModel, driver: Driver, plan: dict[int, tuple[str, float | None]],
                 seconds: float) -> None:
        self.robot, self.driver, self.plan = robot, driver, plan
        self.keys = driver.keys  # what its closed-loop commands' reflexes read; () for open loop
        self.dt = robot.biped.physics.control_period
        self.ticks = int(round(seconds / self.dt))
        self.joints = list(driver.joints)

    def summary(self) -> dict:
        """What it will do (a deploy's --dry-run)."""
        return {"schedule": [{"at": round(k * self.dt, 6), "command": c, "speed": v} for k, (c, v) in self.plan.items()],
                "seconds": round(self.ticks * self.dt, 6), "joints": self.joints, "tick_s": self.dt}

    def __call__(self, tick: int, readings: np.ndarray | None = None) -> np.ndarray:
        if tick in self.plan:
            self.driver.command(*self.plan[tick])
        return self.driver(tick, readings)

    def stop(self) -> float:
        """`stop`: the posture to the stand pose, then the swing out; how long that takes (s)."""
        return self.driver.stop()


def schedule_source(robot: RobotModel, segments: tuple[Segment, ...], seconds: float, speeds: dict[str, SpeedMap],
                    commands: Mapping[str, Result] | None = None) -> ScheduleController:
    """The schedule's source (of the shipped `commands` unless given); every speed is checked
    against its map before anything runs; the driver holds the schedule's `union`."""
    for segment in segments:
        if segment.speed is not None:
            speeds[segment.command].scale(segment.speed)  # refuses a speed outside the shipped range
    dt = robot.biped.physics.control_period
    plan = {int(round(s.at / dt)): (s.command, s.speed) for s in segments}
    named = union(commands or drive_commands(robot.biped.name), {s.command for s in segments})
    return ScheduleController(robot, Driver(robot, blocks(named), speeds), plan, seconds)


def union(commands: Mapping[str, Result], named: set[str]) -> dict[str, Result]:
    """The commands a schedule's driver holds: every open-loop one and the closed-loop ones it names
    (each gait in the union shapes the hidden oscillators the others run on, so an unused
    closed-loop command is left out rather than changing them)."""
    return {name: result for name, result in commands.items() if not result.gait.closed_loop or name in named}


def blocks(commands: Mapping[str, Result]) -> dict[str, Block]:
    """Each command's result as the driver's building block (its CPG read back, `Block.of`; a
    closed-loop result's reflexes and the readings they take, as its own controller has them)."""
    out = {}
    for name, result in commands.items():
        controller = result.controller(result.robot, result.episode(1.0))
        out[name] = Block.of(result.name, result.gait.joints, result.cpg(), result.settle_s, controller.reflex,
                             controller.keys)
    return out


def run_driver(robot: RobotModel, driver: Driver, plan: dict[int, tuple[str, float | None]], seconds: float,
               keep_qpos: bool = False) -> Trajectories:
    """The driver given its plan {tick: (command, speed)}: its commands streamed into the engine chunk
    by chunk, or, with a closed-loop command among them, in the closed loop (its reflexes read the
    robot's sensors every tick)."""
    config = EpisodeConfig(episode_s=seconds, settle_s=0.0)  # the driver starts at the stand pose itself
    controller = ScheduleController(robot, driver, plan, seconds)
    if controller.keys:
        return closed_loop(robot, controller, config, Task.of(robot), keep_qpos=keep_qpos)
    chunks = command_chunks(robot, controller, config)
    with Engine(robot, 1) as engine:
        return engine.simulate(chunks, config, Task.of(robot), keep_qpos=keep_qpos, population=1)


_MEASURED: dict[tuple[str, str], SpeedMap] = {}  # by (robot, command)


def shipped_speed_maps(robot: RobotModel, names: list[str]) -> dict[str, SpeedMap]:
    """The speed maps of the shipped commands named, each measured once a process."""
    key = robot.biped.name
    fresh = speed_maps(robot, [n for n in dict.fromkeys(names) if (key, n) not in _MEASURED])
    _MEASURED.update({(key, name): found for name, found in fresh.items()})
    return {name: _MEASURED[key, name] for name in names}


def speed_maps(robot: RobotModel, names: list[str], commands: Mapping[str, Result] | None = None) -> dict[str, SpeedMap]:
    """The speed map of each named command, all measured in one batch: each knob of KNOBS on the grid
    of SPEED_SCALES, a replay each (the gait's own settle from the stand pose, then MAP_S); the map
    kept is the knob whose monotone part spans the widest range of speeds."""
    commands = commands or drive_commands(robot.biped.name)
    if not names:
        return {}
    config = EpisodeConfig(episode_s=MAP_S, settle_s=max(commands[n].settle_s for n in names))
    streams = []
    for name in names:
        block = blocks({name: commands[name]})[name]
        driver = Driver(robot, {name: block})
        sets = [driver.params(name, float(k), knob) for knob in KNOBS for k in SPEED_SCALES]
        cpg = LimitCycle([p.tau for p in sets], [p.amplitude**2 for p in sets], [p.offset for p in sets],
                         a=[p.a for p in sets], b=[p.b for p in sets], alpha=block.alpha, phase=block.phase)
        streams.append(command_chunks(robot, GaitController(robot, driver.joint_ids, cpg, config), config))
    population = len(names) * len(KNOBS) * len(SPEED_SCALES)
    with Engine(robot, MAP_WORKERS) as engine:
        traj = engine.simulate((np.concatenate(c) for c in zip(*streams)), config, Task.of(robot), population=population)
    last = traj.torso.shape[1]
    first = last - int(round(MEASURE_S / traj.timestep))
    speeds = np.full(population, np.nan)
    for row in np.flatnonzero(traj.fall_step < 0):
        pos, yaw = floor_track(traj.torso[row], traj.start)
        gait = commands[names[row // (len(KNOBS) * len(SPEED_SCALES))]].gait
        vx, vy, yaw_rate = velocity(pos, yaw, first, last, traj.timestep)
        speeds[row] = gait.turn * yaw_rate if gait.turn else np.dot([vx, vy], gait.target_direction)
    maps = {}
    for name, rows in zip(names, speeds.reshape(len(names), len(KNOBS), len(SPEED_SCALES))):
        unit = "rad/s" if commands[name].gait.turn else "m/s"
        found = [monotone(name, knob, SPEED_SCALES, row, unit) for knob, row in zip(KNOBS, rows)]
        maps[name] = max(found, key=lambda m: np.nan_to_num(m.range[1] - m.range[0], nan=-1.0))
    return maps


def monotone(name: str, knob: str, scales: np.ndarray, speeds: np.ndarray, unit: str = "m/s") -> SpeedMap:
    """The scales speed(scale) can be inverted on: within each run of neighbouring scales that all
    stood, from its fastest down, those each slower than every faster one (a bump that is not is
    left out); of the runs, the one spanning the widest range of speeds (a scale that fell between
    two that stood splits them: the gait is not safe to morph through it)."""
    best = SpeedMap(name, knob, np.array([1.0]), np.array([np.nan]), unit)
    standing = np.isfinite(speeds)
    edges = np.flatnonzero(np.diff(np.r_[0, standing.astype(int), 0]))
    for begin, stop in zip(edges[::2], edges[1::2]):
        run = speeds[begin:stop]
        kept = [int(np.argmax(run))]
        for i in range(kept[0] - 1, -1, -1):
            if run[i] < run[kept[-1]]:
                kept.append(i)
        kept = [begin + i for i in reversed(kept)]
        found = SpeedMap(name, knob, scales[kept].copy(), speeds[kept].copy(), unit)
        if not np.isfinite(best.speeds).all() or np.ptp(found.speeds) > np.ptp(best.speeds):
            best = found
    return best


def drive(robot: RobotModel, segments: tuple[Segment, ...], seconds: float, speeds: dict[str, SpeedMap],
          keep_qpos: bool = False) -> DriveRun:
    """Walk the schedule for `seconds`; every speed is checked against its map before anything runs."""
    commands = drive_commands(robot.biped.name)
    source = schedule_source(robot, segments, seconds, speeds, commands)
    traj = run_driver(robot, source.driver, source.plan, seconds, keep_qpos)
    return DriveRun(segments, seconds, traj, commands, speeds)


# --- measurements ------------------------------------------------------------------------------

def floor_track(torso: np.ndarray, start: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Torso (x, y) on the floor and unwrapped yaw at every step boundary, (steps + 1, 2) and (steps + 1,),
    sample 0 the start; NaN after a fall."""
    pose = np.vstack([start[None, :2], torso[:, :2]])
    return pose, heading_track(start[3:7], torso[:, 3:7])


def velocity(pos: np.ndarray, yaw: np.ndarray, i0: int, i1: int, timestep: float) -> tuple[float, float, float]:
    """Mean (vx, vy) in the robot's frame (each step's floor displacement turned by minus the torso's
    yaw) and yaw rate, from sample i0 to i1 (NaN if the robot was down by then)."""
    i0 = max(i0, 0)
    duration = (i1 - i0) * timestep
    if i1 <= i0 or not np.isfinite(yaw[i1]):
        return np.nan, np.nan, np.nan
    d = np.diff(pos[i0 : i1 + 1], axis=0)
    mid = 0.5 * (yaw[i0:i1] + yaw[i0 + 1 : i1 + 1])
    c, s = np.cos(mid), np.sin(mid)
    vx = float((c * d[:, 0] + s * d[:, 1]).sum() / duration)
    vy = float((-s * d[:, 0] + c * d[:, 1]).sum() / duration)
    return vx, vy, float((yaw[i1] - yaw[i0]) / duration)


def segment_rows(run: DriveRun) -> list[dict]:
    """One row a segment: the command, its commanded speed, its times, what the robot did (null once down)."""
    traj = run.traj
    pos, yaw = floor_track(traj.torso[0], traj.start)
    per_s = 1.0 / traj.timestep
    rows = []
    for segment, t1 in zip(run.segments, run.ends()):
        i0, i1 = int(round(segment.at * per_s)), int(round(t1 * per_s))
        vx, vy, rate = velocity(pos, yaw, max(i0, i1 - int(round(LAST_S * per_s))), i1, traj.timestep)
        row = {"command": segment.command, "speed": segment.speed, "t0": segment.at, "t1": t1,
               "vx": _json(vx), "vy": _json(vy), "yaw_rate": _json(rate)}
        if segment.command == STOP:
            j0 = max(i0, i1 - int(round(DRIFT_S * per_s)))
            row["drift_m"] = _json(float(np.linalg.norm(pos[i1] - pos[j0])))
        rows.append(row)
    return rows


def nominal(run: DriveRun, segment: Segment) -> np.ndarray:
    """What a segment asks for, (vx, vy, yaw rate): its @speed along its gait's direction, or else its
    result's validation figures (speed along the direction, heading change over the episode)."""
    if segment.command == STOP:
        return np.zeros(3)
    result = run.commands[segment.command]
    figures = result.data.get("validation", {})
    yaw_rate = float(figures.get("heading_change_rad", np.nan)) / float(figures.get("episode_s", np.nan))
    if result.gait.turn:  # a turn's @speed is its yaw rate
        return np.array([0.0, 0.0, yaw_rate if segment.speed is None else result.gait.turn * segment.speed])
    speed = segment.speed if segment.speed is not None else float(figures.get("speed_mps", np.nan))
    target = result.gait.target_direction
    return np.array([speed * target[0], speed * target[1], yaw_rate])


def sliding(run: DriveRun, window_s: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Time (s) and (vx, vy, yaw rate) over the second before it, at every control tick from window_s on."""
    traj = run.traj
    pos, yaw = floor_track(traj.torso[0], traj.start)
    every = max(1, int(round(TICK_S / traj.timestep)))
    width = int(round(window_s / traj.timestep))
    ends = np.arange(width, len(yaw), every)
    values = np.array([velocity(pos, yaw, i - width, i, traj.timestep) for i in ends])
    return ends * traj.timestep, values.reshape(-1, 3)


def _json(value: float) -> float | None:
    return None if not np.isfinite(value) else round(float(value), 4)
