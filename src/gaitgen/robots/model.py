"""A compiled robot: the MuJoCo model plus the index arrays the simulation needs."""

from __future__ import annotations

import copy
from dataclasses import dataclass
from functools import cached_property

import mujoco
import numpy as np

from gaitgen.robots.biped import Biped, Physics
from gaitgen.robots.scene import robot_scene
from gaitgen.robots.servo import ServoSettings

STAND_KEY = "stand_init"


@dataclass(frozen=True)
class RobotModel:
    biped: Biped
    spec: mujoco.MjSpec
    model: mujoco.MjModel
    key: str = ""  # what `robots.load` was given (a name or a role map's path): Ray workers load it again

    @cached_property
    def blind_model(self) -> mujoco.MjModel:
        """The same physics with sensors switched off, for batch evaluation.

        The engine reads the state, never the sensors; computing them (the accelerometer and
        touch sensors need an extra dynamics pass each step) took a third of the step time.
        """
        blind = copy.deepcopy(self.model)
        blind.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
        return blind

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Actuated joints, in actuator (= control vector) order."""
        return tuple(j.name for j in self.biped.actuated)

    @cached_property
    def qpos_index(self) -> np.ndarray:
        """qpos address of each actuated joint."""
        return np.array([self.model.joint(n).qposadr[0] for n in self.joint_names])

    @cached_property
    def qvel_index(self) -> np.ndarray:
        return np.array([self.model.joint(n).dofadr[0] for n in self.joint_names])

    @cached_property
    def ctrl_low(self) -> np.ndarray:
        return self.model.actuator_ctrlrange[:, 0].copy()

    @cached_property
    def ctrl_high(self) -> np.ndarray:
        return self.model.actuator_ctrlrange[:, 1].copy()

    @cached_property
    def max_speed(self) -> np.ndarray:
        return np.array([j.max_speed for j in self.biped.actuated])

    @cached_property
    def max_torque(self) -> np.ndarray:
        return np.array([j.max_torque for j in self.biped.actuated])

    @cached_property
    def force_limit(self) -> np.ndarray:
        """Each servo's force limit (`servo_force_limit`: above max torque on the leg joints)."""
        return self.model.actuator_forcerange[:, 1].copy()

    @property
    def servo_kp(self) -> np.ndarray:
        return self.model.actuator_gainprm[:, 0].copy()

    @cached_property
    def stand_qpos(self) -> np.ndarray:
        return self.model.key(STAND_KEY).qpos.copy()

    @cached_property
    def stand_ctrl(self) -> np.ndarray:
        return self.model.key(STAND_KEY).ctrl.copy()

    @property
    def torso_body(self) -> int:
        return self.model.body(self.biped.root).id

    @cached_property
    def stand_height(self) -> float:
        """Torso frame height in the stand keyframe (before settling)."""
        return float(self.stand_qpos[2])

    @cached_property
    def foot_sensor_index(self) -> np.ndarray:
        """sensordata addresses of the foot force sensors (all feet)."""
        names = [name for foot in self.biped.feet for name, _, _ in foot.fsr]
        return np.array([self.model.sensor(n).adr[0] for n in names])

    @property
    def control_substeps(self) -> int:
        """Physics steps per control period."""
        return int(round(self.biped.physics.control_period / self.model.opt.timestep))

    @property
    def weight(self) -> float:
        return float(mujoco.mj_getTotalmass(self.model) * -self.model.opt.gravity[2])

    def joint_ids(self, names: list[str] | tuple[str, ...]) -> np.ndarray:
        """Actuator indices of the named joints (by role or by the robot's own name); unknown names
        raise KeyError naming them."""
        lookup = {name: i for i, name in enumerate(self.joint_names)}
        missing = [n for n in names if self.biped.resolve(n) not in lookup]
        if missing:
            raise KeyError(f"unknown joint(s) {', '.join(missing)} for robot {self.biped.name}")
        return np.array([lookup[self.biped.resolve(n)] for n in names], dtype=int)

    def limit_targets(self, targets: np.ndarray, previous: np.ndarray) -> np.ndarray:
        """Clip set-points to the joint ranges and slew them at most max_speed per control tick.

        Works on any leading batch shape (..., nu); `previous` is the last commanded target.
        """
        step = self.max_speed * self.biped.physics.control_period
        # np.minimum(np.maximum(...)): np.clip's numbers, 3.9 us a call against its 5.3 on a (32, 26) array (every tick)
        clipped = np.minimum(np.maximum(targets, self.ctrl_low), self.ctrl_high)
        return previous + np.minimum(np.maximum(clipped - previous, -step), step)

    def new_data(self) -> mujoco.MjData:
        data = mujoco.MjData(self.model)
        mujoco.mj_resetDataKeyframe(self.model, data, self.model.key(STAND_KEY).id)
        mujoco.mj_forward(self.model, data)
        return data

    def held_in_air(self, height: float = 0.6) -> tuple[mujoco.MjModel, mujoco.MjData]:
        """The robot with its torso fixed `height` m above the floor, joints at the stand
        keyframe, for servo tests: the legs swing freely, nothing touches the floor.

        Built from the biped's own settings; its qpos/qvel hold the hinges only (no free
        joint), in the same order; actuator order is unchanged.
        """
        spec = robot_scene(self.biped)
        spec.delete(spec.joint(self.biped.free_joint))
        spec.body(self.biped.root).pos = [0.0, 0.0, height]
        model = spec.compile()
        data = mujoco.MjData(model)
        data.qpos[:] = self.stand_qpos[7:]
        data.ctrl[:] = self.stand_ctrl
        mujoco.mj_forward(model, data)
        return model, data

    def to_xml(self) -> str:
        return self.spec.to_xml()


def compile_robot(biped: Biped, physics: Physics | None = None, servo: ServoSettings | None = None) -> RobotModel:
    """The robot on the floor, compiled, with the stand keyframe: the settled equilibrium of the stand pose.

    The servos are P controllers, so under gravity the joints sag a little below their
    targets; the keyframe stores that settled state (soles flat, torso above the origin),
    so that a reset starts at rest instead of sinking for the first second.
    """
    spec = robot_scene(biped, physics, servo)
    model = spec.compile()
    ctrl = np.array([biped.stand_pose.get(j.name, 0.0) for j in biped.actuated])
    qpos = _settle(model, _stand_qpos(biped, model), ctrl)
    spec.add_key(name=STAND_KEY, qpos=qpos, ctrl=ctrl)
    model = spec.compile()
    return RobotModel(biped, spec, model)


def _settle(model: mujoco.MjModel, qpos: np.ndarray, ctrl: np.ndarray, seconds: float = 3.0) -> np.ndarray:
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    data.ctrl[:] = ctrl
    for _ in range(int(seconds / model.opt.timestep)):
        mujoco.mj_step(model, data)
    settled = data.qpos.copy()
    settled[:2] = 0.0
    return settled


def _stand_qpos(biped: Biped, model: mujoco.MjModel) -> np.ndarray:
    """Joint angles of the stand pose; torso orientation and height chosen so the soles are flat."""
    data = mujoco.MjData(model)
    qpos = model.qpos0.copy()
    for joint in biped.hinges:
        leader = biped.slaved.get(joint.name, joint.name)
        qpos[model.joint(joint.name).qposadr[0]] = biped.stand_pose.get(leader, 0.0)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    left = model.body(biped.feet[0].body).id
    torso = model.body(biped.root).id
    # rotate the whole robot so that the left foot frame is aligned with the world
    foot_quat, torso_quat = data.xquat[left].copy(), data.xquat[torso].copy()
    inverse = np.zeros(4)
    mujoco.mju_negQuat(inverse, foot_quat)
    new_torso = np.zeros(4)
    mujoco.mju_mulQuat(new_torso, inverse, torso_quat)
    qpos[3:7] = new_torso
    qpos[:3] = 0.0
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    sole_z = min(data.xpos[model.body(f.body).id][2] + f.sole_centre[2] for f in biped.feet)
    qpos[2] = -sole_z + 1e-4
    return qpos
