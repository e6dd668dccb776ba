"""A robot read from an MJCF file: the file as it is, with gaitgen's servos, sensors and contact filter.

What changes in the file, and only this: its actuators are replaced by gaitgen's position servo
(one a joint, `robots.servo`, with the role map's gains: by default RoboCup 3D's PD motor, clipped
as one to the joint's actuatorfrcrange; or the Nao's servo, whose damping becomes the joint's);
each foot gets four FSR touch sites on its sole, the torso an IMU site,
the model gaitgen's sensors (under the names `robots.biped.add_sensors` gives every robot) and a
tracking camera; the collision geoms get gaitgen's contact filter (the robot touches the floor,
and one leg's shin and foot the other's, as the Nao's do), so robots in race lanes cannot touch.
Its masses, inertias, joints, ranges, armature, friction loss, geoms and own sensors are kept; a
joint whose role has sign -1 has its axis reversed (`flip`: the same joint, its angle counted the
Nao's way).
The floor, light and options come from the scene (`robots.scene`), as a Menagerie scene file
includes a robot file.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from gaitgen.errors import UsageError
from gaitgen.robots.biped import Biped, Foot, add_camera, add_fsr_sites, add_sensors, contact_group
from gaitgen.robots.servo import ServoSettings, add_servo

FSR_NAMES = ("FL", "FR", "RL", "RR")  # front/rear, left/right: the Nao's four sole cells


def load_file(path: str | Path, label: str) -> tuple[mujoco.MjSpec, float]:
    """The MJCF file parsed and compiled once as it is (so a broken file is one line here, not later),
    and the robot's height at its zero pose, from its colliding geoms' bounding spheres."""
    try:
        spec = mujoco.MjSpec.from_file(str(path))
        model = spec.compile()
    except Exception as error:  # MuJoCo raises ValueError for both parse and compile errors
        message = str(error).strip().splitlines()[0] if str(error).strip() else error.__class__.__name__
        raise UsageError(f"{label}: {path} does not compile as MJCF: {message}") from None
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    solid = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
    z, r = data.geom_xpos[solid, 2], model.geom_rbound[solid]
    return spec, float((z + r).max() - (z - r).min())


def hinges(spec: mujoco.MjSpec) -> list[mujoco.MjsJoint]:
    return [j for j in spec.joints if j.type == mujoco.mjtJoint.mjJNT_HINGE]


def flip(spec: mujoco.MjSpec, names: tuple[str, ...] | set[str]) -> None:
    """Reverse the axis of the joints `names`: the same physical joint, its angle counted the other way
    (range, reference and spring reference negated), so that it bends the Nao's way (a role's sign -1)."""
    for name in names:
        joint = spec.joint(name)
        joint.axis = -np.asarray(joint.axis)
        low, high = joint.range
        joint.range = [-high, -low]
        joint.ref, joint.springref = -joint.ref, -joint.springref


def sole_of(spec: mujoco.MjSpec, body: str, geom: str, side: str, label: str) -> Foot:
    """The foot whose sole is the box `geom` of `body` (or the body's one box geom that collides)."""
    try:
        foot = spec.body(body)
    except Exception:
        foot = None
    if foot is None:
        raise UsageError(f"{label}: feet.{side}.body: {body} is not a body of the robot file")
    boxes = [g for g in foot.geoms if g.type == mujoco.mjtGeom.mjGEOM_BOX and (g.contype or g.conaffinity)]
    if geom:
        boxes = [g for g in foot.geoms if g.name == geom]
        if not boxes:
            raise UsageError(f"{label}: feet.{side}.sole: {geom} is not a geom of body {body}")
        if boxes[0].type != mujoco.mjtGeom.mjGEOM_BOX:
            raise UsageError(f"{label}: feet.{side}.sole: {geom} is not a box (the FSR cells need a flat sole)")
    elif len(boxes) != 1:
        raise UsageError(f"{label}: feet.{side}: body {body} has {len(boxes)} colliding box geoms, not one; "
                         f"name the sole with feet.{side}.sole")
    sole = boxes[0]
    if not np.allclose(sole.quat, [1, 0, 0, 0]):
        raise UsageError(f"{label}: feet.{side}.sole: the sole box must be aligned with the foot body's frame")
    half, pos = np.asarray(sole.size[:3], dtype=float), np.asarray(sole.pos, dtype=float)
    cx, cy, bottom = float(pos[0]), float(pos[1]), float(pos[2] - half[2])
    prefix = "L" if side == "left" else "R"
    cells = tuple((f"{prefix}Fsr{cell}", cx + (half[0] if cell[0] == "F" else -half[0]) / 2,
                   cy + (half[1] if cell[1] == "L" else -half[1]) / 2) for cell in FSR_NAMES)
    return Foot(body, tuple(float(v) for v in 2 * half), (cx, cy, bottom), cells, sole_geom=sole.name or "")


def mjcf_spec(biped: Biped, servo: ServoSettings | None = None) -> mujoco.MjSpec:
    """The robot of an MJCF file with gaitgen's servos, sensors, sites, camera and contact filter
    (`servo`, if given, for every joint instead of the role map's)."""
    spec = mujoco.MjSpec.from_file(biped.mjcf)
    flip(spec, biped.flipped)
    spec.modelname = biped.name
    spec.compiler.autolimits = True
    for actuator in list(spec.actuators):
        spec.delete(actuator)
    root = spec.body(biped.root)
    root.add_site(name="imu", pos=biped.imu_pos, size=[0.005, 0, 0])
    root.add_site(name="gyro", pos=biped.gyro_pos, size=[0.005, 0, 0])
    for joint in hinges(spec):
        settings = servo or biped.servo_of(joint.name)
        if settings.kind == "p":  # the damping is the joint's (the Nao's servo); "pd" keeps the file's
            joint.damping = [settings.damping, 0.0, 0.0]
    for joint in biped.actuated:
        add_servo(spec, joint, servo or biped.servo_of(joint.name))
    for follower, leader in biped.slaved.items():
        spec.add_equality(type=mujoco.mjtEq.mjEQ_JOINT, name1=follower, name2=leader,
                          data=np.r_[0, 1, 0, 0, 0, np.zeros(7)])
    for geom in spec.geoms:
        if geom.contype or geom.conaffinity:
            geom.contype, geom.conaffinity = contact_group(biped, geom.parent.name)
    for foot in biped.feet:
        add_fsr_sites(spec.body(foot.body), foot)
    add_sensors(spec, biped)
    add_camera(root, 1.6 * biped.height, 0.45 * biped.height)  # the Nao's view: 0.9 m out, 0.35 m up, for 0.57 m
    return spec
