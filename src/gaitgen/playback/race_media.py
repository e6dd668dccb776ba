"""A race's pictures: each lane's distance against time, and a video of the whole field with each
robot's name, distance and speed above its head."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from gaitgen.playback.race import RaceResult
from gaitgen.plotting import pyplot, save_png
from gaitgen.sim.render import draw_text, frame_stride, project


def forward_positions(result: RaceResult) -> tuple[np.ndarray, list[np.ndarray]]:
    """Episode time (s) and each lane's displacement along its target (m), NaN after a fall."""
    out = []
    for traj, lane in zip(result.trajectories, result.lanes):
        out.append((traj.torso[0, traj.settle_steps :, :2] - traj.start[:2]) @ lane.task.target)
    steps = max(len(a) for a in out)
    time = (np.arange(steps) + 1) * result.trajectories[0].timestep
    return time, [np.pad(a, (0, steps - len(a)), constant_values=np.nan) for a in out]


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
