"""Readings of each robot in a race scene (`robots.scene.lanes_scene`): what a closed-loop lane reads.

Each lane's robot is read as the robot alone is (`StateSensors`, `state_keys` order): its own state
out of the scene's (in its lane's frame) and its sole touch sensors out of the scene's sensor data.
"""

from __future__ import annotations

import mujoco
import numpy as np

from gaitgen.robots import RobotModel
from gaitgen.robots.scene import Lanes, lane_prefix
from gaitgen.sensing.state import FULL, StateSensors, touch_model


class LaneSensors:
    def __init__(self, robot: RobotModel, scene: Lanes) -> None:
        self.scene = scene
        single = touch_model(robot)
        self.reader = StateSensors(robot, single)
        self.keys = self.reader.keys
        names = [single.sensor(i).name for i in range(single.nsensor)]
        if single.nsensordata != len(names):
            raise ValueError("the touch model's sensors must be one number each")
        self._adr = np.array([[scene.model.sensor(lane_prefix(k) + name).adr[0] for name in names]
                              for k in range(len(scene.offsets))])

    def read(self, state: np.ndarray, sensordata: np.ndarray) -> np.ndarray:
        """The scene's full state (nstate,) and sensor data (nsensordata,) -> (lanes, keys)."""
        return np.concatenate([self.reader.read(self.scene.lane_states(k, state[None]), sensordata[None, adr])
                               for k, adr in enumerate(self._adr)])

    def at_rest(self, state: np.ndarray) -> np.ndarray:
        """The readings of the scene at `state` before its first step (its sensors computed by a forward pass)."""
        data = mujoco.MjData(self.scene.model)
        mujoco.mj_setState(self.scene.model, data, state, FULL)
        mujoco.mj_forward(self.scene.model, data)
        return self.read(state, data.sensordata)
