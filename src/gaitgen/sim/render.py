"""Headless rendering (MUJOCO_GL=egl): snapshots, tracking-camera videos, text drawn on frames."""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from functools import lru_cache
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from gaitgen.progress import counted  # noqa: E402
from gaitgen.robots import RobotModel  # noqa: E402
from gaitgen.storage import atomic_path  # noqa: E402

VIDEO_FPS = 25


def frame_stride(timestep: float, fps: int = VIDEO_FPS) -> int:
    """Physics steps between two video frames."""
    return max(1, int(round(1.0 / (fps * timestep))))


NAO_EXTENT = 0.66  # m, the Nao's model extent, which the camera's 1.1 m distance frames


def _camera(robot: RobotModel, distance: float = 1.1) -> mujoco.MjvCamera:
    """A camera that follows the torso, as far out as frames the robot (a T1 is twice the Nao's size)."""
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    camera.trackbodyid = robot.torso_body
    camera.distance = distance * max(1.0, robot.model.stat.extent / NAO_EXTENT)
    camera.azimuth = 135.0
    camera.elevation = -15.0
    return camera


def frames(robot: RobotModel, qpos: Iterable[np.ndarray], width: int = 640, height: int = 480,
           model: mujoco.MjModel | None = None) -> Iterable[np.ndarray]:
    """RGB frames of the robot at each given qpos, seen by a camera that follows the torso; `model`:
    a world's (its bumps drawn; the robot's own by default)."""
    model = robot.model if model is None else model
    data = mujoco.MjData(model)
    camera = _camera(robot)
    with mujoco.Renderer(model, height=height, width=width) as renderer:
        for q in qpos:
            data.qpos[:] = q
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera)
            yield renderer.render().copy()


def save_image(image: np.ndarray, path: Path) -> None:
    import imageio.v3 as iio

    with atomic_path(path) as tmp:
        iio.imwrite(tmp, image, extension=".png")


def save_video(images: Iterable[np.ndarray], path: Path, fps: int, total: int | None = None) -> int:
    """Encode an MP4 (H.264 via imageio-ffmpeg); returns the number of frames.

    The frames are counted on stderr as they are rendered and written (`total`: how many will come,
    if the caller knows): software rendering takes minutes for a 30 s film, and silence looks hung.
    """
    import imageio.v2 as imageio

    count = 0
    with atomic_path(path) as tmp:
        with imageio.get_writer(tmp, fps=fps, codec="libx264", format="FFMPEG", macro_block_size=8) as writer:
            for image in counted(images, f"video {path.name}", total, "frames"):
                writer.append_data(image)
                count += 1
    return count


@lru_cache(maxsize=None)
def _font(size: int):
    from PIL import ImageFont

    return ImageFont.load_default(size=size)


def draw_text(image: np.ndarray, labels: Sequence[tuple[float, float, str]], size: int = 14,
              anchor: str = "la") -> np.ndarray:
    """The frame with each (x, y, text) written at pixel (x, y), white on a dark box.

    `anchor` is Pillow's text anchor ("la": (x, y) is the top left, "md": the bottom centre).
    Pillow's own font: no font files needed, and a 640 x 360 frame takes well under a millisecond.
    """
    from PIL import Image, ImageDraw

    picture = Image.fromarray(image)
    draw = ImageDraw.Draw(picture)
    font = _font(size)
    for x, y, text in labels:
        left, top, right, bottom = draw.multiline_textbbox((x, y), text, font=font, anchor=anchor, align="center")
        draw.rectangle((left - 3, top - 2, right + 3, bottom + 2), fill=(20, 20, 20))
        draw.multiline_text((x, y), text, font=font, anchor=anchor, fill=(255, 255, 255), align="center")
    return np.asarray(picture)


def project(renderer: mujoco.Renderer, points: np.ndarray) -> np.ndarray:
    """Pixel (x, y) of world points (n, 3) in the renderer's last scene (NaN behind the camera)."""
    camera = renderer.scene.camera[0]
    pos, forward, up = (np.array(v, dtype=float) for v in (camera.pos, camera.forward, camera.up))
    right = np.cross(forward, up)
    rel = np.asarray(points, dtype=float) - pos
    depth = rel @ forward
    depth = np.where(depth > 1e-6, depth, np.nan)
    x, y = (rel @ right) * camera.frustum_near / depth, (rel @ up) * camera.frustum_near / depth
    top, bottom = camera.frustum_top, camera.frustum_bottom
    half = camera.frustum_width or 0.5 * (top - bottom) * renderer.width / renderer.height
    return np.column_stack([(x - camera.frustum_center + half) / (2 * half) * renderer.width,
                            (top - y) / (top - bottom) * renderer.height])
