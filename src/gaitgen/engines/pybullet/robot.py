"""The Nao in a second physics engine, PyBullet: the same robot table (`gaitgen.robots.urdf`), the
same servo, the same contacts, so a controller's walk can be checked outside MuJoCo.

The servo is MuJoCo's, written as torque control:

- tau = clip(kp (command - q), -limit, limit) - damping qdot (limit: `servo_force_limit`), sent before every step
  (PyBullet's torques last one step); the default velocity motors are replaced by motors of
  target velocity 0 and force = friction loss, which is dry joint friction as a constraint,
  as MuJoCo's frictionloss is.
- Armature: PyBullet has no joint armature, so each hinge is geared 1:1 (JOINT_GEAR) to a
  world-fixed rotor whose inertia about its axis is the armature: the same term MuJoCo adds
  to the joint's diagonal of the mass matrix. Without it the explicit damping at 5 ms blows
  up on the light joints (damping dt / I is about 20 on an ankle roll). The gears are
  constraints, so the solver iterates until they hold (`SOLVER_ITERATIONS`).
- RHipYawPitch: URDF has no joint equality, but PyBullet's JOINT_GEAR with a position error
  correction (erp) is one: RHipYawPitch has no motor of its own and is geared 1:1 to
  LHipYawPitch, as MuJoCo's equality makes one motor drive both. (Driving it with a second
  servo to the same command doubles the motor: in a 0.4 rad step it ran up to 0.16 rad ahead.)
- Contacts as in MuJoCo: every part touches the floor; only the shins and feet of one leg
  touch those of the other (collision groups); friction 1.0 (Bullet multiplies the two
  bodies' coefficients: floor 1 x link 1), no spinning or rolling friction (MuJoCo's condim 3).
"""

from __future__ import annotations

import os
import tempfile

import numpy as np

from gaitgen.robots import RobotModel
from gaitgen.robots.servo import servo_force_limit
from gaitgen.robots.urdf import urdf
from gaitgen.sim.trajectories import MAX_JOINT_SPEED


def _quiet_import():
    """pybullet's C module prints its build time on stderr when imported: keep stderr for errors."""
    import sys

    sys.stderr.flush()
    saved, devnull = os.dup(2), os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 2)
    try:
        import pybullet
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)
    return pybullet


pb = _quiet_import()
# Bullet's solver is projected Gauss-Seidel: its iterations are not MuJoCo's (Newton, converged in
# a few). Chosen so the armature gears hold: on the shipped walk the rotors' speed differs from
# their joints' by 21 % of the joint speeds at PyBullet's default 50, 8 % at 100, 3 % at 200,
# 0.9 % at 400 (the walk then turned 2.5 rad in 30 s at 50, 0.12 at 100, 0.03 at 200, 0.01 at 400).
SOLVER_ITERATIONS = 400
SLAVE_ERP = 0.8  # the slaved joint's angle error corrected per step (0: velocities only, it then lags)
SETTLE_S = 3.0  # hold the stand pose first, as `compile_robot` settles MuJoCo's stand keyframe
_FLOOR, _BODY, _LEFT, _RIGHT = 1, 2, 4, 8  # collision group bits


class PyBulletRobot:
    """One robot on a floor in its own PyBullet client (DIRECT), stepped at the MuJoCo model's step."""

    def __init__(self, robot: RobotModel) -> None:
        self.robot = robot
        biped, model = robot.biped, robot.model
        self.client = cid = pb.connect(pb.DIRECT)
        self.dt = float(model.opt.timestep)
        pb.setGravity(*model.opt.gravity, physicsClientId=cid)
        pb.setPhysicsEngineParameter(fixedTimeStep=self.dt, numSolverIterations=SOLVER_ITERATIONS,
                                     numSubSteps=0, physicsClientId=cid)
        self.floor = pb.createMultiBody(0, pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=cid),
                                        physicsClientId=cid)
        self.body = _load_urdf(urdf(biped), cid)
        joints = {pb.getJointInfo(self.body, i, physicsClientId=cid)[1].decode(): i
                  for i in range(pb.getNumJoints(self.body, physicsClientId=cid))}
        self.joint_index = joints
        self.hinges = [j.name for j in biped.hinges]  # every hinge, slaved one included
        self.hinge_ids = [joints[n] for n in self.hinges]
        actuated = {name: k for k, name in enumerate(robot.joint_names)}
        self.command_column = np.array([actuated.get(n, 0) for n in self.hinges])  # ctrl entry of each hinge
        self.kp = np.array([biped.servo.kp if n in actuated else 0.0 for n in self.hinges])  # slaved: no motor
        self.force_limit = np.array([servo_force_limit(biped.joint(n), biped.servo) for n in self.hinges])
        self.damping = biped.servo.damping
        self.qpos_address = np.array([model.joint(n).qposadr[0] for n in self.hinges])
        self._contacts_and_friction(biped)
        self._rotors(biped.servo.armature)
        for follower, leader in biped.slaved.items():
            gear = pb.createConstraint(self.body, joints[leader], self.body, joints[follower], pb.JOINT_GEAR,
                                       [0, 0, 1], [0, 0, 0], [0, 0, 0], physicsClientId=cid)
            pb.changeConstraint(gear, gearRatio=-1, maxForce=1e4, erp=SLAVE_ERP, physicsClientId=cid)
        pb.setJointMotorControlArray(self.body, self.hinge_ids, pb.VELOCITY_CONTROL,
                                     targetVelocities=[0.0] * len(self.hinge_ids),
                                     forces=[biped.servo.frictionloss] * len(self.hinge_ids), physicsClientId=cid)
        for name, i in joints.items():  # MuJoCo has no velocity cap: the damping limits speed
            pb.changeDynamics(self.body, i, maxJointVelocity=10 * MAX_JOINT_SPEED, physicsClientId=cid)
        self.inertial = pb.getDynamicsInfo(self.body, -1, physicsClientId=cid)[3:5]  # torso CoM frame in its link frame

    def _contacts_and_friction(self, biped) -> None:
        cid = self.client
        parents = {j.child: j.parent for j in biped.joints}
        legs = {}
        for foot, bit in zip(biped.feet, (_LEFT, _RIGHT)):
            name = foot.body
            for _ in range(3):  # foot, ankle, shin: the parts that touch the other leg (as in `biped._leg_of`)
                legs[name] = bit
                name = parents[name]
        other = {_LEFT: _RIGHT, _RIGHT: _LEFT}
        for link, index in [(biped.root, -1)] + [(pb.getJointInfo(self.body, i, physicsClientId=cid)[12].decode(), i)
                                                  for i in range(pb.getNumJoints(self.body, physicsClientId=cid))]:
            bit = legs.get(link, _BODY)
            mask = _FLOOR | other.get(bit, 0)
            pb.setCollisionFilterGroupMask(self.body, index, bit, mask, physicsClientId=cid)
            pb.changeDynamics(self.body, index, lateralFriction=1.0, spinningFriction=0.0, rollingFriction=0.0,
                              restitution=0.0, physicsClientId=cid)
        pb.setCollisionFilterGroupMask(self.floor, -1, _FLOOR, _FLOOR | _BODY | _LEFT | _RIGHT, physicsClientId=cid)
        friction = biped.physics.floor_friction[0]
        pb.changeDynamics(self.floor, -1, lateralFriction=friction, spinningFriction=0.0, rollingFriction=0.0,
                          restitution=0.0, physicsClientId=cid)

    def _rotors(self, armature: float) -> None:
        """One world-fixed rotor per hinge, inertia = armature about its axis, geared 1:1 to the hinge."""
        cid, count = self.client, len(self.hinge_ids)
        self.rotors = pb.createMultiBody(
            baseMass=0, basePosition=[0, 0, -5], linkMasses=[1e-3] * count,
            linkCollisionShapeIndices=[-1] * count, linkVisualShapeIndices=[-1] * count,
            linkPositions=[[0, 0, 0]] * count, linkOrientations=[[0, 0, 0, 1]] * count,
            linkInertialFramePositions=[[0, 0, 0]] * count, linkInertialFrameOrientations=[[0, 0, 0, 1]] * count,
            linkParentIndices=[0] * count, linkJointTypes=[pb.JOINT_REVOLUTE] * count,
            linkJointAxis=[[0, 0, 1]] * count, physicsClientId=cid)
        for k in range(count):
            pb.changeDynamics(self.rotors, k, localInertiaDiagonal=[armature] * 3, physicsClientId=cid)
            gear = pb.createConstraint(self.body, self.hinge_ids[k], self.rotors, k, pb.JOINT_GEAR, [0, 0, 1],
                                       [0, 0, 0], [0, 0, 0], physicsClientId=cid)
            pb.changeConstraint(gear, gearRatio=-1, maxForce=1e4, erp=0.0, physicsClientId=cid)
        pb.setJointMotorControlArray(self.rotors, list(range(count)), pb.VELOCITY_CONTROL,
                                     forces=[0.0] * count, physicsClientId=cid)

    def close(self) -> None:
        pb.disconnect(self.client)

    def reset(self, qpos: np.ndarray) -> None:
        """A MuJoCo qpos of the robot (torso frame x y z qw qx qy qz, then hinges), at rest."""
        cid = self.client
        w, x, y, z = qpos[3:7]
        pos, orn = pb.multiplyTransforms(qpos[:3], [x, y, z, w], *self.inertial)
        pb.resetBasePositionAndOrientation(self.body, pos, orn, physicsClientId=cid)
        pb.resetBaseVelocity(self.body, [0, 0, 0], [0, 0, 0], physicsClientId=cid)
        for k, (joint, angle) in enumerate(zip(self.hinge_ids, qpos[self.qpos_address])):
            pb.resetJointState(self.body, joint, float(angle), 0.0, physicsClientId=cid)
            pb.resetJointState(self.rotors, k, float(angle), 0.0, physicsClientId=cid)

    def joints(self) -> tuple[np.ndarray, np.ndarray]:
        states = pb.getJointStates(self.body, self.hinge_ids, physicsClientId=self.client)
        return np.array([s[0] for s in states]), np.array([s[1] for s in states])

    def step(self, command: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One physics step under the servo, command = MuJoCo's ctrl vector; the (q, qdot, tau) before it."""
        q, qdot = self.joints()
        target = command[self.command_column]
        servo = np.clip(self.kp * (target - q), -self.force_limit, self.force_limit)
        pb.setJointMotorControlArray(self.body, self.hinge_ids, pb.TORQUE_CONTROL,
                                     forces=(servo - self.damping * qdot).tolist(), physicsClientId=self.client)
        pb.stepSimulation(physicsClientId=self.client)
        return servo, qdot

    def torso(self) -> np.ndarray:
        """Torso link frame as MuJoCo's free joint has it: x y z qw qx qy qz."""
        com, orn = pb.getBasePositionAndOrientation(self.body, physicsClientId=self.client)
        inverse = pb.invertTransform(*self.inertial)
        pos, (x, y, z, w) = pb.multiplyTransforms(com, orn, *inverse)
        return np.array([*pos, w, x, y, z])

    def hold(self, seconds: float, command: np.ndarray) -> np.ndarray:
        """Hold one command for `seconds`; the torso pose after each step (steps, 7)."""
        out = np.empty((int(round(seconds / self.dt)), 7))
        for i in range(len(out)):
            self.step(command)
            out[i] = self.torso()
        return out


def _load_urdf(text: str, cid: int) -> int:
    """`loadURDF` reads a path: the text goes through a temporary file, removed at once."""
    with tempfile.NamedTemporaryFile("w", suffix=".urdf", delete=False) as handle:
        handle.write(text)
    try:
        flags = pb.URDF_USE_INERTIA_FROM_FILE | pb.URDF_USE_SELF_COLLISION | pb.URDF_USE_SELF_COLLISION_EXCLUDE_ALL_PARENTS
        return pb.loadURDF(handle.name, [0, 0, 1], flags=flags, physicsClientId=cid)
    finally:
        os.unlink(handle.name)


def standing(robot: RobotModel, seconds: float = SETTLE_S) -> PyBulletRobot:
    """A PyBullet robot reset to MuJoCo's stand keyframe and settled under the stand command."""
    world = PyBulletRobot(robot)
    world.reset(robot.stand_qpos)
    world.hold(seconds, robot.stand_ctrl)
    return world
