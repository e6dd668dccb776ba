"""`gaitgen stand`: hold the stand pose and measure how still the robot stays."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import mujoco
import numpy as np

from gaitgen.robots import RobotModel
from gaitgen.sensing.posture import fallen, tilt


@dataclass(frozen=True)
class StandReport:
    seconds: float
    fell: bool
    min_torso_height_m: float
    drift_m: float
    foot_force_over_weight: float
    max_tilt_deg: float

    def to_dict(self) -> dict:
        return asdict(self)


def stand(robot: RobotModel, seconds: float) -> StandReport:
    """Simulate the robot holding its stand pose from the stand keyframe."""
    model = robot.model
    data = robot.new_data()
    data.ctrl[:] = robot.stand_ctrl
    steps = int(round(seconds / model.opt.timestep))
    last_second = int(round(1.0 / model.opt.timestep))
    start = data.qpos[:2].copy()
    heights = np.empty(steps)
    quats = np.empty((steps, 4))
    force = []
    for i in range(steps):
        mujoco.mj_step(model, data)
        heights[i] = data.qpos[2]
        quats[i] = data.qpos[3:7]
        if i >= steps - last_second:
            force.append(data.sensordata[robot.foot_sensor_index].sum())
    return StandReport(
        seconds=seconds,
        fell=bool(fallen(heights, quats, robot.stand_height).any()),
        min_torso_height_m=float(heights.min()),
        drift_m=float(np.linalg.norm(data.qpos[:2] - start)),
        foot_force_over_weight=float(np.mean(force) / robot.weight),
        max_tilt_deg=float(np.rad2deg(tilt(quats).max())),
    )
