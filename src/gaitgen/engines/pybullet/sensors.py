"""The Nao's sensors in PyBullet, under the ALMemory names and in the units of `gaitgen.sensing.keys`.

    sensors = BulletSensors(world)   # world: a `engines.pybullet.robot.PyBulletRobot`
    values = sensors.read()          # (keys,) now, in `sensing.state.state_keys` order

so a closed-loop gait's feedback (`control.feedback.GaitFeedback`) reads PyBullet exactly as it
reads MuJoCo in evaluation:
- joint positions: the hinges' angles (rad);
- FSRs: per sole quadrant, the normal forces of the foot's floor contacts whose point lies inside
  that quadrant's touch site (its box in the foot frame, taken from the MuJoCo model: the volume
  MuJoCo's touch sensor sums over), in kg (/ g); TotalWeight their sum;
- InertialSensor AngleX/Y/Z: roll, pitch, yaw of the torso link frame (`sensing.keys.torso_angles`);
  GyroscopeX/Y/Z: the torso's angular velocity in the torso frame (rad/s), as MuJoCo's free
  joint (and its gyro site) gives it.
"""

from __future__ import annotations

import numpy as np

from gaitgen.engines.pybullet.robot import PyBulletRobot, pb
from gaitgen.sensing.posture import heading
from gaitgen.sensing.sensors import torso_angles
from gaitgen.sensing.state import state_keys


def _rotation(xyzw) -> np.ndarray:
    return np.array(pb.getMatrixFromQuaternion(xyzw)).reshape(3, 3)


class BulletSensors:
    def __init__(self, world: PyBulletRobot) -> None:
        robot, model, cid = world.robot, world.robot.model, world.client
        self.world = world
        self.keys = state_keys(robot)
        self.gravity = float(-model.opt.gravity[2])
        links = {pb.getJointInfo(world.body, i, physicsClientId=cid)[12].decode(): i
                 for i in range(pb.getNumJoints(world.body, physicsClientId=cid))}
        self._feet = []
        for foot in robot.biped.feet:
            sites = [model.site(name) for name, _, _ in foot.fsr]
            if any(model.body(site.bodyid[0]).name != foot.body for site in sites):
                raise ValueError(f"the FSR sites of {foot.body} are not on that body")
            centres = np.array([site.pos for site in sites])
            halves = np.array([site.size for site in sites])
            self._feet.append((links[foot.body], centres, halves))

    def read(self) -> np.ndarray:
        world, cid = self.world, self.world.client
        parts = [world.joints()[0]]
        for link, centres, halves in self._feet:
            kg = self._cells(link, centres, halves) / self.gravity
            parts += [kg, [kg.sum()]]
        pose = world.torso()
        quat = pose[3:7]  # wxyz of the torso link frame
        w, x, y, z = quat
        omega = _rotation([x, y, z, w]).T @ np.array(pb.getBaseVelocity(world.body, physicsClientId=cid)[1])
        parts += [torso_angles(quat), omega, pose[0:2], [heading(quat)]]
        return np.concatenate(parts)

    def _cells(self, link: int, centres: np.ndarray, halves: np.ndarray) -> np.ndarray:
        """Normal force (N) on each of one foot's FSR sites from its floor contacts."""
        world, cid = self.world, self.world.client
        force = np.zeros(len(centres))
        points = pb.getContactPoints(bodyA=world.body, bodyB=world.floor, linkIndexA=link, physicsClientId=cid)
        if not points:
            return force
        origin, orn = pb.getLinkState(world.body, link, physicsClientId=cid)[4:6]
        rotation = _rotation(orn)
        for point in points:
            local = rotation.T @ (np.array(point[5]) - np.array(origin))  # the point on the foot, foot frame
            inside = np.all(np.abs(local - centres) <= halves, axis=1)
            force += inside * point[9]
        return force
