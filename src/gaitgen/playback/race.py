"""Races: several robots walking side by side in one MuJoCo scene, each with its own controller.

The scene (`robots.scene.lanes_scene`) holds one copy of the robot per lane, the lanes
LANE_SPACING apart across the walking direction and unable to touch, so a robot's race is its
replay up to floating-point rounding (tests/test_race.py measures how close).

A lane's controller is a result file (its CPG's servo commands, exactly as `gaitgen replay`
computes them) or a Webots `.motion` file (keyframes, `playback.motion`). Both are open loop:
the race's commands are computed first and the scene runs through the simulation's one chunk
loop (the solver's warm start restarts at the same chunk ends, so the numbers match a replay).
Each lane is scored by its own `Task`: a lateral lane scores as its replay does.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from gaitgen.control.timeline import EpisodeConfig
from gaitgen.errors import UsageError
from gaitgen.playback.motion import Motion, motion_commands, read_motion
from gaitgen.plotting import pyplot, save_png
from gaitgen.results import locate, read_result, shipped_results
from gaitgen.robots import RobotModel
from gaitgen.robots.scene import Lanes, lanes_scene
from gaitgen.sim.engine import new_trajectories
from gaitgen.sim.render import draw_text, frame_stride, project
from gaitgen.sim.runner import OpenLoop, RolloutPhysics, run_chunks, split
from gaitgen.sim.task import Metrics, Task
from gaitgen.sim.trajectories import Recorder, Trajectories


@dataclass(frozen=True)
class Lane:
    """One runner: its name, servo commands from tick 0, settle period and task."""

    name: str
    commands: np.ndarray  # (ticks, nu)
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
        result = read_result(path)
        config = result.episode(seconds)
        return Lane(result.name, result.commands(robot, config), config.settle_s, result.task(robot))
    raise UsageError(f"lane {path}: give a result file (.json) or a keyframe motion (.motion)")


def _motion_lane(robot: RobotModel, path: Path, seconds: float, name: str) -> Lane:
    return motion_lane(robot, read_motion(path), seconds, name, str(path))


def motion_lane(robot: RobotModel, motion: Motion, seconds: float, name: str, label: str | None = None) -> Lane:
    """A keyframe motion's lane, scored forward; also `gaitgen export`'s check of what it writes."""
    config = EpisodeConfig(episode_s=seconds)
    return Lane(name, motion_commands(robot, motion, config, label or name), config.settle_s, Task.of(robot))


def unique_names(lanes: list[Lane]) -> list[Lane]:
    """Lane names as given, with " (2)", " (3)" ... after a name seen before (the table needs them apart)."""
    seen: dict[str, int] = {}
    out = []
    for lane in lanes:
        seen[lane.name] = seen.get(lane.name, 0) + 1
        name = lane.name if seen[lane.name] == 1 else f"{lane.name} ({seen[lane.name]})"
        out.append(Lane(name, lane.commands, lane.settle_s, lane.task))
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
    """Run every lane for its settle + `seconds` in one scene; score each lane like a replay."""
    scene = lanes_scene(robot.biped, robot.model, robot.joint_names, len(lanes))
    sub = robot.control_substeps
    ticks = max(len(lane.commands) for lane in lanes)
    control = np.empty((ticks, scene.model.nu))
    for k, lane in enumerate(lanes):  # a lane with a shorter settle holds its last command at the end
        control[:, scene.ctrl_index[k]] = np.pad(lane.commands, ((0, ticks - len(lane.commands)), (0, 0)), mode="edge")
    configs = [EpisodeConfig(episode_s=seconds, settle_s=lane.settle_s) for lane in lanes]
    trajs = [new_trajectories(robot, 1, config, False) for config in configs]
    recorder = _LaneRecorder(robot, scene, lanes, trajs, keep_frames)
    source = OpenLoop(split(control[None], configs[0].chunk_steps(robot) // sub))
    physics = RolloutPhysics(scene.model, 1)
    try:
        run_chunks(physics, scene.initial_state(robot.stand_qpos)[None], source, recorder, sub)
    finally:
        physics.close()
    metrics = [lane.task.score(traj) for traj, lane in zip(trajs, lanes)]
    frames = np.concatenate(recorder.frames) if recorder.frames else np.empty((0, scene.model.nq))
    return RaceResult(lanes, metrics, trajs, frames, scene, seconds)


def forward_positions(result: RaceResult) -> tuple[np.ndarray, list[np.ndarray]]:
    """Episode time (s) and each lane's displacement along its target (m), NaN after a fall."""
    out = []
    for traj, lane in zip(result.trajectories, result.lanes):
        out.append((traj.torso[0, traj.settle_steps :, :2] - traj.start[:2]) @ lane.task.target)
    steps = max(len(a) for a in out)
    time = (np.arange(steps) + 1) * result.trajectories[0].timestep
    return time, [np.pad(a, (0, steps - len(a)), constant_values=np.nan) for a in out]


# --- pictures ---------------------------------------------------------------------------------

def save_plot(result: RaceResult, path: Path) -> None:
    """Forward position against time, one line a lane, a cross where a robot fell."""
    plt = pyplot()
    time, positions = forward_positions(result)
    fig, ax = plt.subplots(figsize=(7, 4), dpi=110)
    for lane, along, metrics in zip(result.lanes, positions, result.metrics):
        speed = metrics.speed_mps[0]
        (line,) = ax.plot(time, along, label=f"{lane.name} ({speed:.3f} m/s{', fell' if metrics.fell[0] else ''})")
        if metrics.fell[0]:
            last = np.flatnonzero(np.isfinite(along))
            if last.size:
                ax.plot(time[last[-1]], along[last[-1]], "x", color=line.get_color(), markersize=9)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("distance along the target (m)")
    ax.set_title(f"race over {result.seconds:g} s")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    save_png(fig, path)


def video_frames(result: RaceResult, width: int = 640, height: int = 360, labels: bool = True):
    """Frames of the whole field: a camera beside the lanes that follows the runners' mean x.

    With `labels`, each robot carries its lane's name and distance along its target so far
    (m, from the stand pose; "fell" once down), and a clock shows the episode time (s, from the
    end of the settle). Shadows and floor reflections are off: with software (EGL on CPU)
    rendering they cost three quarters of each frame, and a 30 s race has 750 frames.
    """
    model = result.scene.model
    data = mujoco.MjData(model)
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.azimuth = 150.0
    camera.elevation = -22.0
    across = 1.4 + 1.1 * float(np.ptp(result.scene.offsets))
    torso = result.scene.qpos_index[:, :3]
    every = frame_stride(model.opt.timestep)
    settles = {lane.settle_s for lane in result.lanes}
    settle = settles.pop() if len(settles) == 1 else 0.0
    with mujoco.Renderer(model, height=height, width=width) as renderer:
        for i, qpos in enumerate(result.frames):
            data.qpos[:] = qpos
            mujoco.mj_forward(model, data)
            x = qpos[torso[:, 0]]
            camera.lookat[:] = [float(x.min() + x.max()) / 2, 0.0, 0.2]
            camera.distance = across + 0.9 * float(np.ptp(x))  # back off as the field spreads out
            renderer.update_scene(data, camera)
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
            image = renderer.render()
            if labels:
                step = i * every
                image = _label_frame(image, result, project(renderer, qpos[torso] + [0, 0, 0.32]), step,
                                     (step + 1) * model.opt.timestep - settle)
            yield image.copy()


def _label_frame(image: np.ndarray, result: RaceResult, heads: np.ndarray, step: int, time: float) -> np.ndarray:
    """Each lane's name, distance and speed over the last second above its robot's head, the clock
    in the top left corner."""
    texts = []
    for (u, v), lane, traj in zip(heads, result.lanes, result.trajectories):
        torso = traj.torso[0, : step + 1, :2]
        seen = np.flatnonzero(np.isfinite(torso[:, 0]))
        along = (torso[seen] - traj.start[:2]) @ lane.task.target if seen.size else np.zeros(1)
        second = int(round(1.0 / traj.timestep))
        speed = (along[-1] - along[-1 - second]) if along.size > second else 0.0  # m over the last 1 s
        down = traj.fall_step[0] >= 0 and step >= traj.fall_step[0]
        if np.isfinite(u):
            state = "fell" if down else f"{speed:.2f} m/s"
            texts.append((u, v, f"{lane.name}\n{float(along[-1]):.2f} m, {state}"))
    image = draw_text(image, texts, size=13, anchor="md")
    return draw_text(image, [(8, 8, f"t = {time:5.2f} s")], size=16)
