"""Races: several robots walking side by side in one MuJoCo scene, each with its own controller.

The scene (`robots.scene.lanes_scene`) holds one copy of the robot per lane, the lanes
LANE_SPACING apart across the walking direction and unable to touch, so a robot's race is its
replay up to floating-point rounding (tests/test_race.py measures how close).

A lane's controller is a result's (`Result.controller`: its CPG and, for a closed-loop gait, its
feedback) or a Webots `.motion` file's keyframes (`playback.motion`, a `CommandTable`). A race of
open-loop lanes has its commands made a chunk ahead and runs in the simulation's 1 s chunks (the
solver's warm start restarts at the same chunk ends, so the numbers match a replay); with a
closed-loop lane in it, the scene runs one control tick at a time, each closed-loop lane reading
its own robot's sensors under ALMemory's names (`LaneSensors`), as its closed-loop replay does.
Each lane is scored by its own `Task`: a lateral lane scores as its replay does.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from gaitgen.control.base import CommandTable, Controller
from gaitgen.control.timeline import EpisodeConfig
from gaitgen.errors import UsageError
from gaitgen.playback.motion import Motion, motion_commands, read_motion
from gaitgen.results import locate, read_result, shipped_results
from gaitgen.robots import RobotModel
from gaitgen.robots.scene import Lanes, lanes_scene
from gaitgen.sensing.lanes import LaneSensors
from gaitgen.sensing.state import columns
from gaitgen.sim.engine import new_trajectories
from gaitgen.sim.render import frame_stride
from gaitgen.sim.runner import OpenLoop, RolloutPhysics, run_chunks, split
from gaitgen.sim.task import Metrics, Task
from gaitgen.sim.trajectories import Recorder, Trajectories


@dataclass(frozen=True)
class Lane:
    """One runner: its name, its controller (one row) over `ticks` control ticks, settle period and task."""

    name: str
    controller: Controller
    ticks: int
    settle_s: float
    task: Task


@dataclass
class RaceResult:
    lanes: list[Lane]
    metrics: list[Metrics]  # one single-row Metrics a lane
    trajectories: list[Trajectories]
    frames: np.ndarray  # (frames, scene nq) at VIDEO_FPS
    scene: Lanes
    seconds: float

    def rows(self) -> list[dict[str, Any]]:
        out = []
        for lane, metrics in zip(self.lanes, self.metrics):
            row = metrics.row(0)
            out.append({"name": lane.name, "speed_mps": row["speed_mps"], "fell": row["fell"],
                        "fall_time_s": row["fall_time_s"], "distance_m": row["distance_m"],
                        "drift_m": row["drift_m"], "fitness": row["fitness"], "failure": row["failure"]})
        return out


def shipped_motions() -> dict[str, Any]:
    """The keyframe motions shipped in gaitgen.gaits, by name (file name without .motion)."""
    files = resources.files("gaitgen.gaits")
    return {entry.name[: -len(".motion")]: entry for entry in files.iterdir() if entry.name.endswith(".motion")}


def load_lane(robot: RobotModel, path: Path, seconds: float) -> Lane:
    """A lane from a result file (.json), a keyframe motion (.motion) or a shipped motion's or result's name."""
    if not path.exists() and path.suffix not in (".json", ".motion"):
        shipped = shipped_motions()
        if str(path) in shipped_results():
            return load_lane(robot, locate(path), seconds)
        if str(path) not in shipped:
            names = ", ".join(sorted(shipped) + sorted(shipped_results()))
            raise UsageError(f"lane {path}: not a file, nor a shipped motion or result (shipped: {names})")
        with resources.as_file(shipped[str(path)]) as file:
            return _motion_lane(robot, file, seconds, str(path))
    if path.suffix == ".motion":
        return _motion_lane(robot, path, seconds, path.stem)
    if path.suffix == ".json":
        result = read_result(path, robot.key)
        config = result.episode(seconds, result.walk_command)
        return Lane(result.name, result.controller(robot, config), config.ticks(robot), config.settle_s,
                    result.task(robot))
    raise UsageError(f"lane {path}: give a result file (.json) or a keyframe motion (.motion)")


def _motion_lane(robot: RobotModel, path: Path, seconds: float, name: str) -> Lane:
    return motion_lane(robot, read_motion(path), seconds, name, str(path))


def motion_lane(robot: RobotModel, motion: Motion, seconds: float, name: str, label: str | None = None) -> Lane:
    """A keyframe motion's lane, scored forward; also `gaitgen export`'s check of what it writes."""
    config = EpisodeConfig(episode_s=seconds)
    commands = motion_commands(robot, motion, config, label or name)
    return Lane(name, CommandTable(commands), len(commands), config.settle_s, Task.of(robot))


def unique_names(lanes: list[Lane]) -> list[Lane]:
    """Lane names as given, with " (2)", " (3)" ... after a name seen before (the table needs them apart)."""
    seen: dict[str, int] = {}
    out = []
    for lane in lanes:
        seen[lane.name] = seen.get(lane.name, 0) + 1
        name = lane.name if seen[lane.name] == 1 else f"{lane.name} ({seen[lane.name]})"
        out.append(dataclasses.replace(lane, name=name))
    return out


class _LaneRecorder:
    """Records the scene's one row of states as each lane's own trajectory.

    The race runs to its end (the video shows the fallen too); lanes past their own episode
    or fallen are no longer recorded.
    """

    def __init__(self, robot: RobotModel, scene: Lanes, lanes: list[Lane], trajs: list[Trajectories],
                 keep_frames: bool) -> None:
        self.scene, self.trajs = scene, trajs
        self.recorders = [Recorder(robot, lane.task, traj) for lane, traj in zip(lanes, trajs)]
        self.alive = np.ones(len(lanes), dtype=bool)
        self.every = frame_stride(scene.model.opt.timestep) if keep_frames else 0
        self.frames: list[np.ndarray] = []
        self._checked: list[tuple[int, int, np.ndarray, Any]] = []

    def started(self, rows: np.ndarray, c0: int, state: np.ndarray) -> None:
        pass

    def stops(self, states: np.ndarray, c0: int) -> _Never:
        self._checked = []
        for k in np.flatnonzero(self.alive):
            steps = min(c0 + states.shape[1], self.trajs[k].torso.shape[1]) - c0
            if steps > 0:
                lane_states = self.scene.lane_states(k, states[0, :steps])[None]
                self._checked.append((k, steps, lane_states, self.recorders[k].stops(lane_states, c0)))
        return _Never(np.zeros(1, dtype=bool))

    def record(self, rows: np.ndarray, c0: int, states: np.ndarray, control: np.ndarray, stops) -> None:
        for k, steps, lane_states, lane_stops in self._checked:
            lane_control = control[:, :steps, self.scene.ctrl_index[k]]
            self.alive[k] = not self.recorders[k].record(np.array([0]), c0, lane_states, lane_control, lane_stops)[0]
        if self.every:
            self.frames.append(states[0, (-c0) % self.every :: self.every, 1 : 1 + self.scene.model.nq])


@dataclass(frozen=True)
class _Never:
    ended: np.ndarray


def race(robot: RobotModel, lanes: list[Lane], seconds: float, keep_frames: bool = False) -> RaceResult:
    """Run every lane for its settle + `seconds` in one scene; score each lane like a replay. A lane
    past its own ticks holds its last command."""
    scene = lanes_scene(robot.biped, robot.model, robot.joint_names, len(lanes))
    sub = robot.control_substeps
    ticks = max(lane.ticks for lane in lanes)
    configs = [EpisodeConfig(episode_s=seconds, settle_s=lane.settle_s) for lane in lanes]
    trajs = [new_trajectories(robot, 1, config, False) for config in configs]
    recorder = _LaneRecorder(robot, scene, lanes, trajs, keep_frames)
    state = scene.initial_state(robot.stand_qpos)[None]
    closed = any(lane.controller.keys for lane in lanes)
    if closed:
        source = _RaceLoop(robot, scene, lanes, ticks, state[0])
    else:
        source = OpenLoop(split(_commands(scene, lanes, ticks)[None], configs[0].chunk_steps(robot) // sub))
    physics = RolloutPhysics(scene.model, 1, sensors=closed)
    try:
        run_chunks(physics, state, source if not closed else source.bind(physics), recorder, sub)
    finally:
        physics.close()
    metrics = [lane.task.score(traj) for traj, lane in zip(trajs, lanes)]
    frames = np.concatenate(recorder.frames) if recorder.frames else np.empty((0, scene.model.nq))
    return RaceResult(lanes, metrics, trajs, frames, scene, seconds)


def _commands(scene: Lanes, lanes: list[Lane], ticks: int) -> np.ndarray:
    """Every open-loop lane's commands, tick by tick, in the scene's actuator order (ticks, scene nu)."""
    control = np.empty((ticks, scene.model.nu))
    for k, lane in enumerate(lanes):
        last = None
        for tick in range(ticks):
            last = lane.controller(tick, None)[0] if tick < lane.ticks else last
            control[tick, scene.ctrl_index[k]] = last
    return control


class _RaceLoop:
    """The closed-loop race's source: one tick a chunk, each lane's controller on its own readings."""

    prefetch = False

    def __init__(self, robot: RobotModel, scene: Lanes, lanes: list[Lane], ticks: int, state: np.ndarray) -> None:
        self.scene, self.lanes, self.ticks, self.tick = scene, lanes, ticks, 0
        self.sensors = LaneSensors(robot, scene)
        self.wanted = [columns(self.sensors.keys, lane.controller.keys) for lane in lanes]
        self.values = self.sensors.at_rest(state)  # (lanes, keys): what the next tick reads
        self.last = np.zeros((len(lanes), robot.model.nu))
        self.physics: RolloutPhysics | None = None

    def bind(self, physics: RolloutPhysics) -> _RaceLoop:
        self.physics = physics
        return self

    def next(self, rows: np.ndarray, states: np.ndarray | None) -> np.ndarray | None:
        if states is not None:
            self.values = self.sensors.read(states[0, -1], self.physics.touch(rows)[0])
        if self.tick >= self.ticks:
            return None
        control = np.empty((1, 1, self.scene.model.nu))
        for k, lane in enumerate(self.lanes):
            if self.tick < lane.ticks:
                readings = self.values[k : k + 1, self.wanted[k]] if self.wanted[k].size else None
                self.last[k] = lane.controller(self.tick, readings)[0]
            control[0, 0, self.scene.ctrl_index[k]] = self.last[k]
        self.tick += 1
        return control
