"""The closed loop: every control tick, the whole population's sensors feed the CPG and the commands.

A `Reflex` (`control.feedback.GaitFeedback` for a gait file's `[feedback]`) maps the sensor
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
from gaitgen.control.shaping import CommandShaper, scheduled
from gaitgen.sensing.keys import FSR_CELLS, fsr_key, inertial_key, joint_key
from gaitgen.sensing.sensors import torso_angles
from gaitgen.sensing.state import FULL, StateLayout
from gaitgen.control.timeline import EpisodeConfig


CHECK_TICKS = 10  # a closed loop's recorder checks and stores its one-tick chunks ten at a time


class Reflex(Protocol):
    def __call__(self, values: np.ndarray, cpg: Oscillator) -> tuple[np.ndarray | None, np.ndarray | None]: ...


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
