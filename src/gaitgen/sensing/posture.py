"""Torso posture from simulated states, vectorised over any leading batch/time shape.

One definition of "fallen" serves the stand check, the supervisor and the replay.
"""

from __future__ import annotations

import numpy as np

from gaitgen.sensing.sensors import torso_angles

FALL_HEIGHT_FRACTION = 0.6
FALL_TILT_RAD = np.deg2rad(50.0)


def tilt(quat: np.ndarray) -> np.ndarray:
    """Angle between the torso's z axis and the world's vertical, from (..., 4) wxyz quaternions."""
    x, y = quat[..., 1], quat[..., 2]  # indexed, not unpacked: a batch's tick is a few microseconds
    up_z = 1.0 - 2.0 * (x * x + y * y)
    return np.arccos(np.minimum(np.maximum(up_z, -1.0), 1.0))  # a clip (cheaper: robots.model.limit_targets)


def tilt_of_angles(roll: float, pitch: float) -> float:
    """`tilt` from the IMU's AngleX (roll) and AngleY (pitch), as a robot's ALMemory gives them."""
    return float(np.arccos(np.clip(np.cos(roll) * np.cos(pitch), -1.0, 1.0)))


def heading(quat: np.ndarray) -> np.ndarray:
    """Yaw of the torso's forward (x) axis projected on the floor, radians."""
    w, x, y, z = quat[..., 0], quat[..., 1], quat[..., 2], quat[..., 3]
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def heading_track(start: np.ndarray, quats: np.ndarray) -> np.ndarray:
    """Heading of the `start` pose (4,) and then of each of `quats` (..., steps, 4), unwrapped along
    the steps: (..., steps + 1) radians that count every turn (a turning gait passes pi). After a
    pose that is NaN (a fall: the rest of an episode's poses are NaN) every value is NaN."""
    yaw = heading(quats)
    first = np.broadcast_to(heading(start), yaw.shape[:-1] + (1,))
    return np.unwrap(np.concatenate([first, yaw], axis=-1), axis=-1)


LEANS = ("forward", "left", "backward", "right")  # counter-clockwise from the torso's heading


def lean_direction(quat: np.ndarray) -> str:
    """The nearest of `LEANS` to where one torso pose (4,) leans: how a fall went. From its roll and
    pitch as the IMU reads them (`sensors.torso_angles`, yaw first): in the heading's frame the up axis
    leans cos(roll) sin(pitch) forward and -sin(roll) to the left."""
    roll, pitch, _ = torso_angles(quat)
    forward, left = np.cos(roll) * np.sin(pitch), -np.sin(roll)
    return LEANS[int(np.round(np.arctan2(left, forward) / (np.pi / 2))) % 4]


def fallen(height: np.ndarray, quat: np.ndarray, stand_height: float) -> np.ndarray:
    """Torso below 60% of its standing height, or tilted more than 50 degrees."""
    return (height < FALL_HEIGHT_FRACTION * stand_height) | (tilt(quat) > FALL_TILT_RAD)
