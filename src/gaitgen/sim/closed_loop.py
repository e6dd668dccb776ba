"""The closed loop: every control tick, the batch's readings go to its `Controller` and its commands
to the physics.

The readings are computed from the physics state and the sole touch sensors
(`sensing.state.StateSensors`, in `state_keys` order); the controller gets the columns of the keys
it names (`controller.keys`), so a gait's reflexes read here exactly what they read from PyBullet's
sensors or from ALMemory on the robot.

Two physics run the same loop through `runner.run_chunks`, one control tick a chunk:
`runner.RolloutPhysics(..., sensors=True, per_thread=True)` (mujoco.rollout on C threads, the batched
engine) and `runner.StepPhysics` (one MjData a row, stepped in Python: the reference). Both start
every tick's solve cold, so they give the same numbers, bit for bit (a test).
"""

from __future__ import annotations

import numpy as np

from gaitgen.control.base import Controller
from gaitgen.control.timeline import EpisodeConfig
from gaitgen.robots import RobotModel
from gaitgen.sensing.state import StateSensors, columns

CHECK_TICKS = 10  # a closed loop's recorder checks and stores its one-tick chunks ten at a time


class ClosedLoop:
    """A run_chunks source: one tick of commands at a time from a controller and the batch's readings.

    Before the first tick the readings are those of the reset pose (the sensors of the stand
    keyframe); then each tick reads the state the previous tick ended in (one tick of delay, as
    the real robot's readings arrive one DCM cycle late). Rows that fell keep their last readings.
    """

    prefetch = False

    def __init__(self, robot: RobotModel, controller: Controller, config: EpisodeConfig, sensors: StateSensors,
                 touch, first: np.ndarray) -> None:
        self.controller, self.sensors, self.touch = controller, sensors, touch
        self.ticks, self.tick = config.ticks(robot), 0
        self.values = first  # (rows, state keys): the readings the next tick is computed from
        self._wanted = columns(sensors.keys, controller.keys)
        self._parts = sensors.parts_of(controller.keys)  # only what the controller reads is computed

    def next(self, rows: np.ndarray, states: np.ndarray | None) -> np.ndarray | None:
        if states is not None and self._parts:
            self.values[rows] = self.sensors.read(states[:, -1], self.touch(rows), self._parts)
        if self.tick >= self.ticks:
            return None
        readings = self.values[:, self._wanted] if self._wanted.size else None
        command = self.controller(self.tick, readings)
        self.tick += 1
        return command[:, None]
