"""The joint servos: a P controller whose force limit puts the motor's torque-speed line on the joint."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import mujoco


class ServoJoint(Protocol):
    """What a servo needs of a joint (`robots.biped.Joint` has it): its name, range and motor limits."""

    name: str
    lower: float
    upper: float
    max_torque: float
    max_speed: float
    stall_torque: float


@dataclass(frozen=True)
class ServoSettings:
    """Position-servo parameters shared by every motor (joint damping, rotor inertia, ...).

    `kind` "p" is the Nao's identified servo: a P controller whose force is clipped, the damping
    the joint's (outside the clip: a torque-speed line). "pd" is RoboCup 3D's motor, `(name q dq kp
    kd tau)`: kp (q* - q) - kd q' clipped as one to the force limit, the damping in the actuator.
    """

    kp: float
    damping: float
    armature: float
    frictionloss: float
    kind: str = "p"


def servo_force_limit(joint: ServoJoint, servo: ServoSettings) -> float:
    """The actuator's force limit: what it takes to reach the joint's max speed against damping.

    The joint damping stands for the motor's back-EMF and gear losses, so a servo driven
    flat out delivers `limit - damping * speed`, a torque-speed line that ends at no-load
    speed. For the line to end at the joint's max speed, the limit must be damping x max
    speed: for the Nao's leg pitch joints 1.08 N m s/rad x 6.40 rad/s = 6.91 N m, which is
    0.89 of the leg motor's stall torque (59.5 mN m) times the 130.85 reduction (7.79 N m):
    a plausible gearbox efficiency; the identified damping is that line's slope. The roll
    joints (reduction 201.3) get 4.50 N m, well inside their motor's 12.0 N m. The limit never
    exceeds the motor's stall torque at the joint; joints without motor data keep their
    table max torque (so their speed stays below max speed: max torque / damping).
    """
    if joint.stall_torque <= 0.0 or servo.kind == "pd":
        return joint.max_torque
    return min(joint.stall_torque, servo.damping * joint.max_speed)


def add_servo(spec: mujoco.MjSpec, joint: ServoJoint, servo: ServoSettings) -> None:
    """Position servo: force = kp (target - q), clipped to `servo_force_limit` (kind "pd": kp (target -
    q) - kd q', clipped as one; the joint's own damping is then the robot file's).

    The joint's damping (from the servo settings) supplies the velocity term outside the
    clip, so the actuator itself is a pure P controller, as the identified Nao servo is,
    and saturated the joint follows the motor's torque-speed line exactly (the damping is
    integrated implicitly; MuJoCo has no velocity-dependent force limit, and a velocity
    term inside the actuator would be clipped away when it saturates).
    """
    limit = servo_force_limit(joint, servo)
    actuator = spec.add_actuator(name=joint.name, target=joint.name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    actuator.gaintype = mujoco.mjtGain.mjGAIN_FIXED
    actuator.biastype = mujoco.mjtBias.mjBIAS_AFFINE
    actuator.gainprm[0] = servo.kp
    actuator.biasprm[:3] = [0.0, -servo.kp, -servo.damping if servo.kind == "pd" else 0.0]
    actuator.ctrlrange = [joint.lower, joint.upper]
    actuator.ctrllimited = True
    actuator.forcerange = [-limit, limit]
    actuator.forcelimited = True
