"""A `Controller` driving the Nao in PyBullet, tick by tick, scored like MuJoCo's episodes.

Each 10 ms tick the controller gets PyBullet's readings under ALMemory's names (`sensors`), read
from the state the previous tick ended in as evaluation reads MuJoCo's (an open-loop controller
reads none), and its command is held over the tick's two 5 ms steps; the run is recorded in a
`Trajectories` with the same fall rule and divergence check, so the same `Task` scores it.
"""

from __future__ import annotations

import numpy as np

from gaitgen.control.base import Controller
from gaitgen.control.timeline import EpisodeConfig
from gaitgen.engines.pybullet.robot import standing
from gaitgen.engines.pybullet.sensors import BulletSensors
from gaitgen.robots import RobotModel
from gaitgen.sensing.state import columns
from gaitgen.sim.task import Task
from gaitgen.sim.trajectories import MAX_JOINT_SPEED, Trajectories


def run(robot: RobotModel, controller: Controller, config: EpisodeConfig, task: Task) -> Trajectories:
    """One row of `controller` from PyBullet's settled stand pose over `config`'s ticks."""
    ticks, sub = config.ticks(robot), robot.control_substeps
    traj = Trajectories.empty(robot, 1, ticks * sub, config.settle_ticks(robot) * sub, keep_qpos=False)
    world = standing(robot)
    try:
        sensors = BulletSensors(world) if controller.keys else None
        wanted = columns(sensors.keys, controller.keys) if sensors else None
        traj.start = world.torso()
        step = 0
        for tick in range(ticks):
            command = controller(tick, sensors.read()[None, wanted] if sensors else None)[0]
            for _ in range(sub):
                servo, qdot = world.step(command)
                torso = world.torso()
                traj.torso[0, step] = torso
                traj.power[0, step] = float(np.abs(servo * qdot).sum())
                q, qdot_after = world.joints()
                if not (np.isfinite(torso).all() and np.abs(qdot_after).max() < MAX_JOINT_SPEED):
                    traj.failure[0] = f"physics diverged at t={(step + 1) * world.dt:.3f} s"
                    traj.torso[0, step] = np.nan
                if traj.failure[0] or task.fallen(torso[2], torso[3:7]):
                    traj.fall_step[0] = step
                    break
                step += 1
            else:
                continue
            break
        traj.steps_simulated = step + 1
    finally:
        world.close()
    return traj
