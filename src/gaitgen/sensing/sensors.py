"""The real Nao's sensors read from a MuJoCo simulation (an MjData of the robot with its sensors on).

    sensors = Sensors(robot)                         # the keys (`sensing.keys`), in a fixed order
    values = sensors.read(data)                      # (keys,) from an MjData of robot.model

The FSR cells are MuJoCo's touch sensor over each sole quadrant / g (kg); the torso angles come
from the orientation sensor the way the Nao's AngleX/Y/Z read them.
"""

from __future__ import annotations

import mujoco
import numpy as np

from gaitgen.robots import RobotModel
from gaitgen.sensing.keys import ODOMETRY_KEYS, sensor_keys


class Sensors:
    """Which MuJoCo sensor gives each ALMemory key, for one robot model (with sensors on)."""

    def __init__(self, robot: RobotModel) -> None:
        model = robot.model
        self.robot = robot
        self.gravity = float(-model.opt.gravity[2])
        adr = lambda name: int(model.sensor(name).adr[0])  # noqa: E731
        self.joint_names = tuple(j.name for j in robot.biped.hinges)
        self._joints = np.array([adr(f"q_{name}") for name in self.joint_names])
        self._fsr: list[np.ndarray] = []
        for foot in robot.biped.feet:
            self._fsr.append(np.array([adr(name) for name, _, _ in foot.fsr]))
        self._gyro = adr("gyro") + np.arange(3)
        self._accel = adr("accelerometer") + np.arange(3)
        self._quat = adr("orientation") + np.arange(4)
        self.keys = sensor_keys(robot) + ODOMETRY_KEYS
        self.index = {key: k for k, key in enumerate(self.keys)}

    def read(self, data: mujoco.MjData) -> np.ndarray:
        """Every key's value now, in `keys` order (the sensors must have been computed: mj_step or mj_forward)."""
        values = data.sensordata
        parts = [values[self._joints]]
        for cells in self._fsr:
            kg = np.maximum(values[cells], 0.0) / self.gravity
            parts += [kg, [kg.sum()]]
        angles = torso_angles(values[self._quat])
        parts += [angles, values[self._gyro], values[self._accel], data.qpos[0:2], angles[2:]]
        return np.concatenate(parts)

    def select(self, values: np.ndarray, keys: list[str] | tuple[str, ...]) -> np.ndarray:
        """The values of some keys (an unknown key raises KeyError naming it)."""
        return values[..., [self.index[key] for key in keys]]


def torso_angles(quat: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw (rad) of a wxyz quaternion, the way the Nao's AngleX/Y/Z read them."""
    w, x, y, z = quat
    roll = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = np.arcsin(np.minimum(np.maximum(2.0 * (w * y - z * x), -1.0), 1.0))  # a clip (cheaper: robots.model.limit_targets)
    yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return np.array([roll, pitch, yaw])
