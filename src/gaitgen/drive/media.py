"""Pictures of a drive: commanded against measured velocity, and a video with the command on it."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np

from gaitgen.drive.run import DriveRun, floor_track, nominal, sliding, velocity
from gaitgen.drive.velocity import commanded
from gaitgen.plotting import pyplot, save_png
from gaitgen.robots import RobotModel
from gaitgen.sim.render import draw_text, frame_stride, frames

PANELS = (("vx (m/s, forward)", 0), ("vy (m/s, left)", 1), ("yaw rate (rad/s, left)", 2))


def label(segment) -> str:
    return segment.command if segment.speed is None else f"{segment.command}@{segment.speed:g}"


def save_plot(run: DriveRun, path: Path) -> None:
    """Three panels over time: commanded (steps: the @speed, or the result's own validation figures)
    and measured (robot frame, over the last 1 s) vx, vy and yaw rate; a cross where the robot fell."""
    plt = pyplot()
    time, measured = sliding(run)
    ends = run.ends()
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), dpi=110, sharex=True)
    for ax, (title, k) in zip(axes, PANELS):
        edges = [s.at for s in run.segments] + [run.seconds]
        wanted = [nominal(run, s)[k] for s in run.segments]
        ax.stairs(wanted, edges, color="0.3", linestyle="--", label="commanded")
        ax.plot(time, measured[:, k], color="tab:blue", linewidth=1.2, label="measured (last 1 s)")
        for segment, t1 in zip(run.segments, ends):
            ax.axvline(segment.at, color="0.85", linewidth=0.8, zorder=0)
        if run.fall_time_s is not None:
            ax.axvline(run.fall_time_s, color="tab:red", linewidth=1.0)
        ax.set_ylabel(title)
        ax.grid(alpha=0.3)
    top = axes[0]
    for segment, t1 in zip(run.segments, ends):
        top.text(0.5 * (segment.at + t1), 1.02, label(segment), transform=top.get_xaxis_transform(),
                 ha="center", va="bottom", fontsize=8)
    axes[0].legend(loc="lower right", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    fall = f", fell at {run.fall_time_s:.2f} s" if run.fall_time_s is not None else ""
    fig.suptitle(f"drive over {run.seconds:g} s{fall}", y=0.995)
    fig.tight_layout()
    save_png(fig, path)


def video_frames(robot: RobotModel, run: DriveRun) -> Iterator[np.ndarray]:
    """The robot seen by the tracking camera, the clock and the current command in the top left corner."""
    traj = run.traj
    every = frame_stride(traj.timestep)
    steps = np.arange(0, traj.qpos.shape[1], every)
    steps = steps[np.isfinite(traj.qpos[0, steps]).all(axis=1)]
    starts = np.array([s.at for s in run.segments])
    for step, image in zip(steps, frames(robot, traj.qpos[0, steps])):
        t = (step + 1) * traj.timestep
        segment = run.segments[int(np.searchsorted(starts, t, side="right")) - 1]
        yield draw_text(image, [(8, 8, f"t = {t:5.2f} s\n{label(segment)}")], size=16)


def save_velocity_plot(traj, schedule, seconds: float, path: Path, row: int = 0) -> None:
    """A walk engine's drive: three panels over time, the schedule's command (ramps included) and the
    measured velocity in the robot's frame over the last 1 s; a line where the robot fell."""
    plt = pyplot()
    pos, yaw = floor_track(traj.torso[row], traj.start)
    dt = traj.timestep
    every, width = max(1, int(round(0.01 / dt))), int(round(1.0 / dt))
    ends = np.arange(width, len(yaw), every)
    measured = np.array([velocity(pos, yaw, i - width, i, dt) for i in ends]).reshape(-1, 3)
    times = np.arange(0.0, seconds, 0.01)
    wanted = commanded(schedule, times)
    fall = (int(traj.fall_step[row]) + 1) * dt if traj.fall_step[row] >= 0 else None
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), dpi=110, sharex=True)
    for ax, (title, k) in zip(axes, PANELS):
        ax.plot(times, wanted[:, k], color="0.3", linestyle="--", label="commanded")
        ax.plot(ends * dt, measured[:, k], color="tab:blue", linewidth=1.2, label="measured (last 1 s)")
        for segment in schedule:
            ax.axvline(segment.at, color="0.85", linewidth=0.8, zorder=0)
        if fall is not None:
            ax.axvline(fall, color="tab:red", linewidth=1.0)
        ax.set_ylabel(title)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="lower right", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(f"walk engine over {seconds:g} s" + (f", fell at {fall:.2f} s" if fall is not None else ""), y=0.995)
    fig.tight_layout()
    save_png(fig, path)
