"""Races: several robots walking side by side in one MuJoCo scene, each with its own controller.

The scene attaches one copy of the robot per lane (name prefix `laneK/`, the lanes LANE_SPACING
apart across the walking direction). The lanes cannot touch: every contact bit a robot uses
for itself (Nao's leg-against-leg bits) is moved to a bit of its own lane, so only the floor is
shared, and `build_scene` checks that no geom pair across lanes can collide. MuJoCo solves each
constraint island on its own, so a robot's race is its replay up to floating-point rounding
(tests/test_race.py measures how close).

A lane's controller is a result file (its CPG's servo commands, exactly as `gaitgen replay`
computes them) or a Webots `.motion` file (keyframes, see `gaitgen.sim.motion`). Both are open
loop, so the whole race's commands are computed first and the physics runs in `mujoco.rollout`
chunks, like the evaluation engine (the solver's warm start restarts at the same chunk ends, so
the numbers match a single-robot replay).
"""

from __future__ import annotations

import argparse
import io
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from mujoco import rollout

from gaitgen.cli_support import emit, positive
from gaitgen.errors import UsageError
from gaitgen.robots import RobotModel, load
from gaitgen.robots.biped import build_spec
from gaitgen.sim.engine import FULL, Trajectories, empty_trajectories, record_chunk  # lanes score as replays
from gaitgen.sim.episode import EpisodeConfig
from gaitgen.sim.fitness import Metrics, score

LANE_SPACING = 1.0  # m between lanes: far more than a fallen Nao's reach, and the contacts are filtered anyway
SHARED_BITS = 0b11  # contact bits every lane shares (the floor's and the robot-touches-floor bit)
MAX_LANES = 14  # lane k's own bits are the robot's bits above SHARED_BITS shifted by 2k (31-bit masks)
VIDEO_FPS = 25
FORWARD = np.array([1.0, 0.0])  # a keyframe motion's target: the robot's forward direction


@dataclass(frozen=True)
class Lane:
    """One runner: its name, servo commands from tick 0, settle period and target direction."""

    name: str
    commands: np.ndarray  # (ticks, nu)
    settle_s: float
    target: np.ndarray


@dataclass(frozen=True)
class Scene:
    """The compiled race scene and where each lane's robot lives in it."""

    model: mujoco.MjModel
    qpos_index: np.ndarray  # (lanes, robot nq): merged qpos address of each single-robot qpos entry
    qvel_index: np.ndarray  # (lanes, robot nv)
    ctrl_index: np.ndarray  # (lanes, robot nu)
    offsets: np.ndarray  # (lanes,) y of each lane

    def initial_state(self, robot: RobotModel) -> np.ndarray:
        """Every robot in its stand keyframe, moved to its lane."""
        data = mujoco.MjData(self.model)
        for k, y in enumerate(self.offsets):
            qpos = robot.stand_qpos.copy()
            qpos[1] += y
            data.qpos[self.qpos_index[k]] = qpos
        mujoco.mj_forward(self.model, data)
        state = np.empty(mujoco.mj_stateSize(self.model, FULL))
        mujoco.mj_getState(self.model, data, state, FULL)
        return state


@dataclass
class RaceResult:
    lanes: list[Lane]
    metrics: list[Metrics]  # one single-row Metrics a lane
    trajectories: list[Trajectories]
    frames: np.ndarray  # (frames, merged nq) at VIDEO_FPS
    scene: Scene
    seconds: float

    def rows(self) -> list[dict[str, Any]]:
        out = []
        for lane, metrics in zip(self.lanes, self.metrics):
            row = metrics.row(0)
            out.append({"name": lane.name, "speed_mps": row["speed_mps"], "fell": row["fell"],
                        "fall_time_s": row["fall_time_s"], "distance_m": row["distance_m"],
                        "drift_m": row["drift_m"], "failure": row["failure"]})
        return out


def build_scene(robot: RobotModel, lanes: int) -> Scene:
    """One floor and `lanes` robots, lane k at y = k * LANE_SPACING (centred on y = 0).

    Every copy comes from `build_spec`, the builder of `robot.model`, so a lane's robot has
    exactly the single robot's numbers (an MJCF text round trip would round them to 6 digits).
    """
    if not 1 <= lanes <= MAX_LANES:
        raise UsageError(f"a race has 1 to {MAX_LANES} lanes, got {lanes}")
    scene = build_spec(robot.biped)
    for group in (scene.sensors, scene.actuators, scene.equalities):
        for element in list(group):
            scene.delete(element)
    scene.delete(scene.body(robot.biped.root))  # keep the floor, light, options and visuals
    offsets = (np.arange(lanes) - (lanes - 1) / 2) * LANE_SPACING
    children = []  # the child specs must outlive the attach calls
    for k, y in enumerate(offsets):
        child = build_spec(robot.biped)
        children.append(child)
        for geom in child.geoms:
            geom.contype = _lane_bits(geom.contype, k)
            geom.conaffinity = _lane_bits(geom.conaffinity, k)
        frame = scene.worldbody.add_frame(pos=[0.0, y, 0.0])
        frame.attach_body(child.body(robot.biped.root), _prefix(k), "")
    model = scene.compile()
    single = robot.model
    qpos_index, qvel_index = [], []
    for k in range(lanes):
        qpos, qvel = np.empty(single.nq, dtype=int), np.empty(single.nv, dtype=int)
        for j in range(single.njnt):
            merged = model.joint(_prefix(k) + single.joint(j).name)
            size_q = len(single.joint(j).qpos0)
            size_v = 6 if size_q == 7 else 1
            qpos[single.jnt_qposadr[j] : single.jnt_qposadr[j] + size_q] = merged.qposadr[0] + np.arange(size_q)
            qvel[single.jnt_dofadr[j] : single.jnt_dofadr[j] + size_v] = merged.dofadr[0] + np.arange(size_v)
        qpos_index.append(qpos)
        qvel_index.append(qvel)
    ctrl_index = np.array([[model.actuator(_prefix(k) + n).id for n in robot.joint_names] for k in range(lanes)])
    result = Scene(model, np.array(qpos_index), np.array(qvel_index), ctrl_index, offsets)
    _check_isolated(result, single)
    return result


def _prefix(lane: int) -> str:
    return f"lane{lane}/"


def _lane_bits(mask: int, lane: int) -> int:
    return (mask & SHARED_BITS) | ((mask & ~SHARED_BITS) << (2 * lane))


def _check_isolated(scene: Scene, single: mujoco.MjModel) -> None:
    """No geom of one lane can collide with a geom of another (MuJoCo's contype/conaffinity rule)."""
    model = scene.model
    lane_of = np.full(model.ngeom, -1)
    for k in range(len(scene.offsets)):
        bodies = {model.body(_prefix(k) + single.body(b).name).id for b in range(1, single.nbody)}
        lane_of[np.isin(model.geom_bodyid, list(bodies))] = k
    ct, ca = model.geom_contype.astype(np.int64), model.geom_conaffinity.astype(np.int64)
    touch = ((ct[:, None] & ca[None, :]) | (ct[None, :] & ca[:, None])) != 0
    across = (lane_of[:, None] != lane_of[None, :]) & (lane_of[:, None] >= 0) & (lane_of[None, :] >= 0)
    if (touch & across).any():
        raise ValueError("race scene: geoms of different lanes can collide (contact bits overlap)")


def load_lane(robot: RobotModel, path: Path, seconds: float) -> Lane:
    """A lane from a result file (.json) or a keyframe motion (.motion)."""
    from gaitgen.sim.motion import motion_commands, read_motion, result_commands

    if path.suffix == ".motion":
        config = EpisodeConfig(episode_s=seconds)
        return Lane(path.stem, motion_commands(robot, read_motion(path), config, str(path)), config.settle_s, FORWARD)
    if path.suffix == ".json":
        from gaitgen.sim.replay import load_result

        result = load_result(path)
        config = EpisodeConfig(episode_s=seconds, settle_s=float(result.data.get("settle_s", EpisodeConfig.settle_s)))
        return Lane(result.name, result_commands(robot, result, config), config.settle_s, result.gait.target_direction)
    raise UsageError(f"lane {path}: give a result file (.json) or a keyframe motion (.motion)")


def _unique_names(lanes: list[Lane]) -> list[Lane]:
    """Lane names as given, with " (2)", " (3)" ... after a name seen before (the table needs them apart)."""
    seen: dict[str, int] = {}
    out = []
    for lane in lanes:
        seen[lane.name] = seen.get(lane.name, 0) + 1
        name = lane.name if seen[lane.name] == 1 else f"{lane.name} ({seen[lane.name]})"
        out.append(Lane(name, lane.commands, lane.settle_s, lane.target))
    return out


def race(robot: RobotModel, lanes: list[Lane], seconds: float, keep_frames: bool = False) -> RaceResult:
    """Run every lane for its settle + `seconds` in one scene; score each lane like a replay."""
    scene = build_scene(robot, len(lanes))
    model, sub = scene.model, robot.control_substeps
    ticks = max(len(lane.commands) for lane in lanes)
    control = np.empty((ticks, model.nu))
    for k, lane in enumerate(lanes):  # a lane with a shorter settle holds its last command at the end
        control[:, scene.ctrl_index[k]] = np.pad(lane.commands, ((0, ticks - len(lane.commands)), (0, 0)), mode="edge")
    configs = [EpisodeConfig(episode_s=seconds, settle_s=lane.settle_s) for lane in lanes]
    trajs = [empty_trajectories(robot, 1, len(lane.commands) * sub, config, False) for lane, config in zip(lanes, configs)]
    chunk = configs[0].chunk_steps(robot)
    every = max(1, round(1.0 / (VIDEO_FPS * model.opt.timestep)))
    frames = []
    state = scene.initial_state(robot)[None]
    alive = np.ones(len(lanes), dtype=bool)
    data = [mujoco.MjData(model)]
    with rollout.Rollout(nthread=1) as pool:
        for c0 in range(0, ticks * sub, chunk):
            c1 = min(ticks * sub, c0 + chunk)
            ctrl = np.repeat(control[c0 // sub : c1 // sub], sub, axis=0)[None]
            states, _ = pool.rollout(model, data, state, ctrl, nstep=c1 - c0)
            for k in np.flatnonzero(alive):
                steps = min(c1, trajs[k].torso.shape[1]) - c0
                if steps <= 0:
                    continue
                lane_states = _lane_states(scene, k, states[0, :steps])
                lane_ctrl = ctrl[:, :steps, scene.ctrl_index[k]]
                alive[k] = not record_chunk(robot, trajs[k], np.array([0]), c0, lane_states[None], lane_ctrl)[0]
            if keep_frames:
                first = (-c0) % every
                frames.append(states[0, first::every, 1 : 1 + model.nq])
            state = states[:, -1]
    mass = mujoco.mj_getTotalmass(robot.model)
    metrics = [score(traj, lane.target, mass) for traj, lane in zip(trajs, lanes)]
    stacked = np.concatenate(frames) if frames else np.empty((0, model.nq))
    return RaceResult(lanes, metrics, trajs, stacked, scene, seconds)


def _lane_states(scene: Scene, lane: int, states: np.ndarray) -> np.ndarray:
    """Merged full states (n, nstate) -> the lane robot's own (time, qpos, qvel), in its lane's frame."""
    nq = scene.model.nq
    qpos = states[:, 1 + scene.qpos_index[lane]]
    qpos[:, 1] -= scene.offsets[lane]
    qvel = states[:, 1 + nq + scene.qvel_index[lane]]
    return np.concatenate([states[:, :1], qpos, qvel], axis=1)


def forward_positions(result: RaceResult) -> tuple[np.ndarray, list[np.ndarray]]:
    """Episode time (s) and each lane's displacement along its target (m), NaN after a fall."""
    out = []
    for traj, lane in zip(result.trajectories, result.lanes):
        along = (traj.torso[0, traj.settle_steps :, :2] - traj.start[:2]) @ lane.target
        out.append(along)
    steps = max(len(a) for a in out)
    time = (np.arange(steps) + 1) * result.trajectories[0].timestep
    return time, [np.pad(a, (0, steps - len(a)), constant_values=np.nan) for a in out]


# --- pictures ---------------------------------------------------------------------------------

def save_plot(result: RaceResult, path: Path) -> None:
    """Forward position against time, one line a lane, a cross where a robot fell."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from gaitgen.evolve.files import atomic_write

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
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    plt.close(fig)
    atomic_write(path, buffer.getvalue())


def video_frames(result: RaceResult, width: int = 640, height: int = 360):
    """Frames of the whole field: a camera beside the lanes that follows the runners' mean x.

    Shadows and floor reflections are off: with software (EGL on CPU) rendering they cost
    three quarters of each frame, and a 30 s race has 750 frames.
    """
    model = result.scene.model
    data = mujoco.MjData(model)
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.azimuth = 150.0
    camera.elevation = -22.0
    across = 1.4 + 1.1 * float(np.ptp(result.scene.offsets))
    torso_x = result.scene.qpos_index[:, 0]
    with mujoco.Renderer(model, height=height, width=width) as renderer:
        for qpos in result.frames:
            data.qpos[:] = qpos
            mujoco.mj_forward(model, data)
            x = qpos[torso_x]
            camera.lookat[:] = [float(x.min() + x.max()) / 2, 0.0, 0.2]
            camera.distance = across + 0.9 * float(np.ptp(x))  # back off as the field spreads out
            renderer.update_scene(data, camera)
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
            yield renderer.render().copy()


# --- command line -----------------------------------------------------------------------------

def cmd_race(args: argparse.Namespace) -> None:
    from gaitgen.report.render import save_video
    from gaitgen.storage import writable

    video = writable(Path(args.video)) if args.video else None
    plot = writable(Path(args.plot)) if args.plot else None
    if plot is not None and plot.suffix.lower() != ".png":
        raise UsageError(f"--plot must end in .png, got {args.plot}")
    robot = load()
    lanes = _unique_names([load_lane(robot, Path(p), args.seconds) for p in args.lanes])
    result = race(robot, lanes, args.seconds, keep_frames=video is not None)
    summary: dict[str, Any] = {"lanes": result.rows(), "seconds": args.seconds}
    if plot is not None:
        save_plot(result, plot)
        summary["plot"] = str(plot)
    if video is not None:
        summary["video_frames"] = save_video(video_frames(result), video, VIDEO_FPS)
        summary["video"] = str(video)

    def human(s: dict[str, Any]) -> None:
        width = max(4, *(len(row["name"]) for row in s["lanes"]))
        print(f"race over {s['seconds']:g} s, {len(s['lanes'])} lanes {LANE_SPACING:g} m apart")
        print(f"{'lane':<{width}}  {'speed (m/s)':>11}  {'distance (m)':>12}  {'drift (m)':>9}  fall")
        ranked = sorted(s["lanes"], key=lambda row: -row["distance_m"])
        for row in ranked:
            fall = f"fell at {row['fall_time_s']:.2f} s" if row["fell"] else "no fall"
            if row["failure"]:
                fall = row["failure"]
            print(f"{row['name']:<{width}}  {row['speed_mps']:>11.3f}  {row['distance_m']:>12.3f}  {row['drift_m']:>9.3f}  {fall}")
        for key in ("plot", "video"):
            if key in s:
                print(f"wrote {s[key]}")

    emit(summary, args.json, human)


def add_command(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("race", help="several robots side by side in one scene, each with its own controller")
    parser.add_argument("lanes", nargs="+", metavar="LANE", help="result files (.json) or keyframe motions (.motion)")
    parser.add_argument("--seconds", type=positive(float, "--seconds"), default=30.0, help="episode (default 30)")
    parser.add_argument("--video", metavar="PATH.mp4", help="write a video of all lanes")
    parser.add_argument("--plot", metavar="PATH.png", help="write forward position against time")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(func=cmd_race)
