"""Readings from full-physics states: what the batched closed loop feeds its controllers.

The batch model computes only the sole touch sensors (`touch_model`); joint angles, torso angles
and the gyroscope are read off the state itself (the accelerometer, which needs another dynamics
pass, is not read here). `state_keys(robot)` is the order `StateSensors.read` fills.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from gaitgen.robots import RobotModel
from gaitgen.sensing.keys import ODOMETRY_KEYS, sensor_keys
from gaitgen.sensing.sensors import torso_angles

FULL = mujoco.mjtState.mjSTATE_FULLPHYSICS
PARTS = frozenset(("joints", "feet", "torso", "gyro", "odometry"))  # `StateSensors.read`'s groups of columns


@dataclass(frozen=True)
class StateLayout:
    """Slices of a full-physics state vector (..., nstate) for one model."""

    nq: int
    nv: int

    @classmethod
    def of(cls, model: mujoco.MjModel) -> StateLayout:
        return cls(model.nq, model.nv)

    def time(self, states: np.ndarray) -> np.ndarray:
        return states[..., 0]

    def qpos(self, states: np.ndarray) -> np.ndarray:
        return states[..., 1 : 1 + self.nq]

    def qvel(self, states: np.ndarray) -> np.ndarray:
        return states[..., 1 + self.nq : 1 + self.nq + self.nv]


def state_of(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    state = np.empty(mujoco.mj_stateSize(model, FULL))
    mujoco.mj_getState(model, data, state, FULL)
    return state


def state_keys(robot: RobotModel) -> tuple[str, ...]:
    """The ALMemory keys a closed loop reads, in the order of `StateSensors.read`: `sensor_keys`
    but the accelerometer (it needs another dynamics pass), then the robot's pose on the floor."""
    return sensor_keys(robot, accelerometer=False) + ODOMETRY_KEYS


def touch_model(robot: RobotModel) -> mujoco.MjModel:
    """The robot's physics with only the sole touch sensors on (the rest is read from the state)."""
    spec = robot.spec.copy()
    for sensor in list(spec.sensors):
        if sensor.type != mujoco.mjtSensor.mjSENS_TOUCH:
            spec.delete(sensor)
    return spec.compile()


def as_slice(index: np.ndarray) -> np.ndarray | slice:
    """An index as a slice when it is a run of consecutive addresses (it reads a view, not a copy)."""
    if index.size and (np.diff(index) == 1).all():
        return slice(int(index[0]), int(index[-1]) + 1)
    return index


def _size(index: np.ndarray | slice) -> int:
    return index.stop - index.start if isinstance(index, slice) else index.size


class StateSensors:
    """`state_keys` values from full-physics states and the touch sensors of a given model."""

    def __init__(self, robot: RobotModel, model: mujoco.MjModel) -> None:
        self.keys = state_keys(robot)
        self.index = {key: k for k, key in enumerate(self.keys)}
        self.layout = StateLayout.of(model)
        self._q = as_slice(np.array([model.joint(j.name).qposadr[0] for j in robot.biped.hinges]))
        self._touch = [as_slice(np.array([model.sensor(name).adr[0] for name, _, _ in foot.fsr]))
                       for foot in robot.biped.feet]
        self._gravity = float(-model.opt.gravity[2])
        self._joints = len(robot.biped.hinges)
        feet = sum(_size(cells) + 1 for cells in self._touch)
        self._part = (("joints",) * self._joints + ("feet",) * feet + ("torso",) * 3 + ("gyro",) * 3
                      + ("odometry",) * 2 + ("torso",))
        assert len(self._part) == len(self.keys), "state_keys and read's columns disagree"

    def read(self, states: np.ndarray, sensordata: np.ndarray, parts: frozenset[str] = PARTS) -> np.ndarray:
        """(rows, nstate) states and (rows, nsensordata) readings -> (rows, keys), filled in place
        (a closed loop reads every tick: one array, no concatenation). `parts` (of PARTS; `parts_of`)
        fills only those columns, the rest left unset: a controller's few readings, not all 40."""
        qpos, qvel = self.layout.qpos(states), self.layout.qvel(states)
        out = np.empty((states.shape[0], len(self.keys)))
        col = self._joints
        if "joints" in parts:
            out[:, :col] = qpos[:, self._q]
        for cells in self._touch:
            size = _size(cells)
            if "feet" in parts:
                kg = np.maximum(sensordata[:, cells], 0.0) / self._gravity
                out[:, col : col + size] = kg
                out[:, col + size] = kg.sum(axis=1)
            col += size + 1
        if "torso" in parts:
            out[:, col : col + 3] = torso_angles(qpos[:, 3:7].T).T
            out[:, col + 8] = out[:, col + 2]  # the heading is the torso's yaw (AngleZ): the same formula
        if "gyro" in parts:
            out[:, col + 3 : col + 6] = qvel[:, 3:6]  # a free joint's angular velocity is in the body frame
        if "odometry" in parts:
            out[:, col + 6 : col + 8] = qpos[:, 0:2]
        return out

    def parts_of(self, keys: tuple[str, ...]) -> frozenset[str]:
        """The parts of `read` that fill these keys."""
        return frozenset(self._part[self.index[key]] for key in keys)

    def at_rest(self, models: list[mujoco.MjModel], state: np.ndarray) -> np.ndarray:
        """Each row's readings of its reset state (rows, nstate) in its own model (one a row, the same
        object for rows that share one): what a closed loop reads before its first tick. Computed once
        for each model and start, so a row reads its own start (a perturbed trial, a generation's
        start) whatever rows share its batch."""
        out, seen = np.empty((state.shape[0], len(self.keys))), {}
        for row, model in enumerate(models):
            key = (id(model), state[row].tobytes())
            if key not in seen:
                data = mujoco.MjData(model)
                mujoco.mj_setState(model, data, state[row], FULL)
                mujoco.mj_forward(model, data)
                seen[key] = self.read(state[row : row + 1], data.sensordata[None])[0]
            out[row] = seen[key]
        return out


def columns(have: tuple[str, ...], wanted: tuple[str, ...]) -> np.ndarray:
    """Where each wanted key is among the keys read (a controller's readings out of a reader's)."""
    index = {key: k for k, key in enumerate(have)}
    missing = [key for key in wanted if key not in index]
    if missing:
        raise ValueError(f"these readings are not read here: {', '.join(missing)}")
    return np.array([index[key] for key in wanted], dtype=int)
