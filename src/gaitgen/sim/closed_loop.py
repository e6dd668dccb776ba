"""The closed loop: every control tick, the whole population's sensors feed the CPG and the commands.

A `Reflex` (`sim.feedback.GaitFeedback` for a gait file's `[feedback]`) maps the sensor
readings of a tick (population, `feedback_keys`) and the CPG's state to the CPG's
input s (rows, oscillators) and to offsets added to the servo commands (rows, nu); either may be
None. The readings are computed from the physics state (joint angles, torso angles from the
orientation, gyroscope from the torso's angular velocity) and from the sole touch sensors (the
FSRs), so the batch model only computes touch sensors (the accelerometer, which needs another
dynamics pass, is not a feedback signal here).

Two physics run the same loop through `runner.run_chunks`, one control tick a chunk:
`runner.RolloutPhysics(..., sensors=True, per_thread=True)` (mujoco.rollout on C threads, the batched engine) and `runner.StepPhysics`
(one MjData a row, stepped in Python: the reference). Both start every tick's solve cold, so
they give the same numbers, bit for bit (a test).
"""

from __future__ import annotations

from typing import Protocol

import mujoco
import numpy as np

from gaitgen.cpg.base import Oscillator
from gaitgen.robots import RobotModel
from gaitgen.sim.commands import CommandShaper, scheduled
from gaitgen.sim.sensors import FSR_CELLS, fsr_key, inertial_key, joint_key, torso_angles
from gaitgen.sim.state import FULL, StateLayout
from gaitgen.sim.timeline import EpisodeConfig


CHECK_TICKS = 10  # a closed loop's recorder checks and stores its one-tick chunks ten at a time


class Reflex(Protocol):
    def __call__(self, values: np.ndarray, cpg: Oscillator) -> tuple[np.ndarray | None, np.ndarray | None]: ...


def feedback_keys(robot: RobotModel) -> tuple[str, ...]:
    """The ALMemory keys a closed loop reads, in the order of `StateSensors.read`."""
    keys = [joint_key(j.name) for j in robot.biped.hinges]
    for side, foot in zip(("LFoot", "RFoot"), robot.biped.feet):
        keys += [fsr_key(side, FSR_CELLS[name[-2:]]) for name, _, _ in foot.fsr] + [fsr_key(side, "TotalWeight")]
    keys += [inertial_key(f"Angle{a}") for a in "XYZ"] + [inertial_key(f"Gyroscope{a}") for a in "XYZ"]
    return tuple(keys)


def touch_model(robot: RobotModel) -> mujoco.MjModel:
    """The robot's physics with only the sole touch sensors on (the rest is read from the state)."""
    spec = robot.spec.copy()
    for sensor in list(spec.sensors):
        if sensor.type != mujoco.mjtSensor.mjSENS_TOUCH:
            spec.delete(sensor)
    return spec.compile()


class StateSensors:
    """`feedback_keys` values from full-physics states and the touch sensors of a given model."""

    def __init__(self, robot: RobotModel, model: mujoco.MjModel) -> None:
        self.keys = feedback_keys(robot)
        self.index = {key: k for k, key in enumerate(self.keys)}
        self.layout = StateLayout.of(model)
        self._q = np.array([model.joint(j.name).qposadr[0] for j in robot.biped.hinges])
        self._touch = [np.array([model.sensor(name).adr[0] for name, _, _ in foot.fsr]) for foot in robot.biped.feet]
        self._gravity = float(-model.opt.gravity[2])

    def read(self, states: np.ndarray, sensordata: np.ndarray) -> np.ndarray:
        """(rows, nstate) states and (rows, nsensordata) readings -> (rows, keys), filled in place
        (a closed loop reads every tick: one array, no concatenation)."""
        qpos, qvel = self.layout.qpos(states), self.layout.qvel(states)
        out = np.empty((states.shape[0], len(self.keys)))
        col = self._q.size
        out[:, :col] = qpos[:, self._q]
        for cells in self._touch:
            kg = np.maximum(sensordata[:, cells], 0.0) / self._gravity
            out[:, col : col + cells.size] = kg
            out[:, col + cells.size] = kg.sum(axis=1)
            col += cells.size + 1
        out[:, col : col + 3] = torso_angles(qpos[:, 3:7].T).T
        out[:, col + 3 :] = qvel[:, 3:6]  # a free joint's angular velocity is in the body frame
        return out

    def at_rest(self, models: list[mujoco.MjModel], state: np.ndarray) -> np.ndarray:
        """Each row's readings of its reset state (rows, nstate) in its own model (one a row, the same
        object for rows that share one): what a closed loop reads before its first tick."""
        out, seen = np.empty((state.shape[0], len(self.keys))), {}
        for row, model in enumerate(models):
            if id(model) not in seen:
                data = mujoco.MjData(model)
                mujoco.mj_setState(model, data, state[row], FULL)
                mujoco.mj_forward(model, data)
                seen[id(model)] = self.read(state[row : row + 1], data.sensordata[None])[0]
            out[row] = seen[id(model)]
        return out


class ClosedLoop:
    """A run_chunks source: one tick of commands at a time from the CPG and the reflex.

    Before the first tick the readings are those of the reset pose (the sensors of the
    stand keyframe); then each tick reads the state the previous tick ended in (one tick of
    delay, as the real robot's readings arrive one DCM cycle late).
    """

    prefetch = False

    def __init__(self, robot: RobotModel, joint_ids: np.ndarray, cpg: Oscillator, config: EpisodeConfig,
                 sensors: StateSensors, touch, reflex: Reflex | None, first: np.ndarray) -> None:
        self.robot, self.sensors, self.touch, self.reflex = robot, sensors, touch, reflex
        self.cpg = scheduled(cpg, config, robot)  # the episode's tau schedule, if any
        self.shaper = CommandShaper(robot, joint_ids, cpg.shape[0], config.settle_s)
        self.ticks, self.tick = config.ticks(robot), 0
        self.values = first  # (population, keys): the readings the next tick is computed from

    def next(self, rows: np.ndarray, states: np.ndarray | None) -> np.ndarray | None:
        dt = self.robot.biped.physics.control_period
        if states is not None:
            self.values[rows] = self.sensors.read(states[:, -1], self.touch(rows))
        s, offset = (None, None) if self.reflex is None else self.reflex(self.values, self.cpg)
        if self.tick > 0:
            self.cpg.step(dt, s)
        if self.tick >= self.ticks:
            return None
        command = self.shaper(self.tick, self.cpg.targets(), offset)
        self.tick += 1
        return command[:, None]
