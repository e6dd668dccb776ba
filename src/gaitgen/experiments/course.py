"""The course race: the walk engine against the drive of fixed gaits and the shipped keyframe walk on
one waypoint course, each robot alone on the floor, the time to finish.

The course is a list of poses (x m, y m, heading rad) relative to the start, reached in order (a
pose is reached within REACHED_M and REACHED_RAD: the walk engine's goal planner's tolerance).
- the walk engine (RESULT, default the shipped `walk`): its goal planner (`drive.velocity.GoalPlanner`)
  to each pose in turn, without stopping between them;
- the drive of fixed gaits (`control.steer.Driver` over the shipped forward, turn-left and
  turn-right results): turn to face the next pose, walk forward to it, turn to its heading, every
  change of gait through the driver's stop;
- the keyframe walk (the shipped `keyframe-walk.motion`): forward only, so it reaches what lies
  ahead of it at most.
All three steer by the robot's pose on the floor (`sensing.keys.ODOMETRY_KEYS`) in the closed loop.
"""

from __future__ import annotations

import argparse
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from gaitgen.errors import UsageError
from gaitgen.experiments.base import Experiment
from gaitgen.options import positive

COURSE = "1.5,0,0 1.5,1,1.57 0.5,1,3.14"
REACHED_M, REACHED_RAD = 0.10, 0.10  # the goto tolerance
FACE_RAD, ALIGNED_RAD = 0.35, 0.10  # the fixed gaits turn when the bearing is off by more, walk when within


def parse_course(text: str) -> list[tuple[float, float, float]]:
    poses = []
    for token in text.split():
        try:
            pose = tuple(float(v) for v in token.split(","))
        except ValueError:
            pose = ()
        if len(pose) != 3 or not np.isfinite(pose).all():
            raise argparse.ArgumentTypeError(f"--course: {token!r} is not X,Y,THETA")
        poses.append(pose)
    if not poses:
        raise argparse.ArgumentTypeError("--course: give one or more poses X,Y,THETA")
    return poses  # type: ignore[return-value]


def _error(goal, pose) -> np.ndarray:
    """A pose relative to the start (the start is the origin, heading 0) in the robot's frame."""
    d = np.asarray(goal[:2]) - pose[:2]
    c, s = np.cos(pose[2]), np.sin(pose[2])
    return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1], np.angle(np.exp(1j * (goal[2] - pose[2])))])


class _Course:
    """What every runner shares: the course, which pose is next, when each was reached."""

    def __init__(self, course, dt: float) -> None:
        self.course, self.dt, self.next, self.times = course, dt, 0, []

    def check(self, tick: int, pose: np.ndarray) -> np.ndarray | None:
        """The error to the pose being walked to, after counting it reached if it is; None when done."""
        while self.next < len(self.course):
            error = _error(self.course[self.next], pose)
            if np.hypot(*error[:2]) < REACHED_M and abs(error[2]) < REACHED_RAD:
                self.times.append(round(tick * self.dt, 2))
                self.next += 1
                continue
            return error
        return None


class EngineRunner(_Course):
    def __init__(self, engine, course) -> None:
        from gaitgen.drive.velocity import GoalPlanner
        from gaitgen.sensing.keys import ODOMETRY_KEYS

        super().__init__(course, engine.robot.biped.physics.control_period)
        self.engine, self.rows, self.keys = engine, 1, engine.keys + ODOMETRY_KEYS
        self.planner = GoalPlanner(engine, (0.0, 0.0, 0.0))

    def __call__(self, tick: int, readings: np.ndarray) -> np.ndarray:
        own, pose = readings[:, : len(self.engine.keys)], readings[0, len(self.engine.keys):]
        error = self.check(tick, pose)
        command = np.zeros(3) if error is None else self.planner.wanted(error)
        self.engine.command(command)
        return self.engine(tick, own if self.engine.keys else None)

    def stop(self) -> float:
        return self.engine.stop()


class GaitRunner(_Course):
    def __init__(self, driver, course, dt: float) -> None:
        from gaitgen.sensing.keys import ODOMETRY_KEYS

        super().__init__(course, dt)
        self.driver, self.rows, self.keys = driver, 1, driver.keys + ODOMETRY_KEYS
        self.gait = "stop"

    def __call__(self, tick: int, readings: np.ndarray) -> np.ndarray:
        own, pose = readings[:, : len(self.driver.keys)], readings[0, len(self.driver.keys):]
        error = self.check(tick, pose)
        wanted = "stop" if error is None else self._gait_for(error)
        if wanted != self.gait:
            self.driver.command(wanted)
            self.gait = wanted
        return self.driver(tick, own if self.driver.keys else None)

    def _gait_for(self, error: np.ndarray) -> str:
        if np.hypot(*error[:2]) >= REACHED_M:
            bearing = float(np.arctan2(error[1], error[0]))
            turning = self.gait.startswith("turn")
            if abs(bearing) > FACE_RAD or (turning and abs(bearing) > ALIGNED_RAD):
                return "turn-left" if bearing > 0 else "turn-right"
            return "forward"
        return "turn-left" if error[2] > 0 else "turn-right"

    def stop(self) -> float:
        return self.driver.stop()


class MotionRunner(_Course):
    def __init__(self, table, course, dt: float) -> None:
        from gaitgen.sensing.keys import ODOMETRY_KEYS

        super().__init__(course, dt)
        self.table, self.rows, self.keys = table, 1, ODOMETRY_KEYS

    def __call__(self, tick: int, readings: np.ndarray) -> np.ndarray:
        self.check(tick, readings[0])
        return self.table(tick)

    def stop(self) -> float:
        return 0.0


def run(args: argparse.Namespace, out: Path) -> dict[str, Any]:
    from gaitgen.control.steer import Driver
    from gaitgen.control.timeline import EpisodeConfig
    from gaitgen.drive.run import blocks, union
    from gaitgen.drive.schedule import drive_commands
    from gaitgen.drive.velocity import engine_of
    from gaitgen.playback.motion import read_motion
    from gaitgen.playback.race import motion_lane, shipped_motions
    from gaitgen.plotting import save_png
    from gaitgen.results import read_result
    from gaitgen.sim.engine import closed_loop
    from gaitgen.sim.task import Task

    course, seconds = args.course, args.seconds
    if args.video is not None and args.video.suffix != ".mp4":
        raise UsageError(f"--video {args.video}: give a .mp4 path")
    result = read_result(args.result)
    engine, _ = engine_of(result, 1, seconds)
    robot = result.robot
    dt = robot.biped.physics.control_period
    commands = drive_commands(robot.biped.name)
    missing = [name for name in ("forward", "turn-left", "turn-right") if name not in commands]
    if missing:
        raise UsageError(f"experiment course: the drive needs the shipped results of {', '.join(missing)}")
    driver = Driver(robot, blocks(union(commands, {"forward", "turn-left", "turn-right"})), {})
    with resources.as_file(shipped_motions()["keyframe-walk"]) as path:
        keyframes = motion_lane(robot, read_motion(path), seconds, "keyframe-walk")
    runners = {result.name: EngineRunner(engine, course), "fixed gaits (drive)": GaitRunner(driver, course, dt),
               "keyframe-walk": MotionRunner(keyframes.controller, course, dt)}
    config = EpisodeConfig(episode_s=seconds, settle_s=0.0)
    rows, paths = [], {}
    for name, runner in runners.items():
        traj = closed_loop(robot, runner, config, Task.of(robot), keep_qpos=args.video is not None and runner is runners[result.name])
        fell = bool(traj.fall_step[0] >= 0)
        finished = len(runner.times) == len(course)
        rows.append({"runner": name, "reached": len(runner.times), "poses": len(course), "times_s": runner.times,
                     "finish_s": runner.times[-1] if finished else None, "fell": fell,
                     "fall_time_s": round((int(traj.fall_step[0]) + 1) * traj.timestep, 2) if fell else None})
        paths[name] = traj.torso[0, :, :2]
        if args.video is not None and runner is runners[result.name]:
            from gaitgen.playback.replay import video_frames
            from gaitgen.sim.render import VIDEO_FPS, frames, save_video

            qpos = video_frames(traj)
            save_video(frames(robot, qpos), args.video, VIDEO_FPS, total=len(qpos))
    save_png(_figure(course, paths, rows), out / "course.png")
    summary = {"course": [list(p) for p in course], "seconds": seconds, "runners": rows, "plot": str(out / "course.png")}
    if args.video is not None:
        summary["video"] = str(args.video)
    return summary


def _figure(course, paths: dict[str, np.ndarray], rows: list[dict]):
    from matplotlib.figure import Figure

    figure = Figure(figsize=(6.4, 5.2))
    axes = figure.add_subplot()
    for (name, path), row in zip(paths.items(), rows):
        label = f"{name}: " + (f"{row['finish_s']:.1f} s" if row["finish_s"] is not None else
                               f"{row['reached']} of {row['poses']}{', fell' if row['fell'] else ''}")
        axes.plot(path[:, 0], path[:, 1], label=label)
    for k, (x, y, theta) in enumerate(course):
        axes.annotate("", (x + 0.15 * np.cos(theta), y + 0.15 * np.sin(theta)), (x, y), arrowprops={"arrowstyle": "->"})
        axes.plot([x], [y], "ko")
        axes.text(x + 0.04, y + 0.04, str(k + 1))
    axes.set_xlabel("x (m)")
    axes.set_ylabel("y (m)")
    axes.set_aspect("equal")
    axes.legend(fontsize=8)
    axes.set_title("the course: torso paths, and each pose with its heading")
    return figure


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--result", default="walk", help="the walk engine (default: the shipped walk)")
    parser.add_argument("--course", type=parse_course, default=parse_course(COURSE), metavar="'X,Y,THETA ...'",
                        help=f"the poses to reach in order, relative to the start (default '{COURSE}')")
    parser.add_argument("--seconds", type=positive(float, "--seconds"), default=60.0, help="time limit (default 60)")
    parser.add_argument("--video", metavar="PATH.mp4", type=Path, default=None,
                        help="film the walk engine's run")


EXPERIMENT = Experiment("course", "the walk engine against the drive of fixed gaits and the keyframe walk on a "
                        "waypoint course: time to finish", run, add_arguments)
