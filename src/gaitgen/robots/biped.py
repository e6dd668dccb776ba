"""A biped as data, and the builder that turns a table of links and joints into a MuJoCo model.

Everything the rest of gaitgen needs to know about a robot is on `Biped` and on the compiled
`RobotModel`. A robot comes one of two ways: as a table of links (mass, centre of mass, inertia,
collision shapes) and joints (parent, origin, axis, range, motor limits) that `table_spec`
assembles with `mujoco.MjSpec` (the Nao, from its published numbers), or as an MJCF file and a
role map (`robots.rolemap`, `robots.mjcf`: the Booster T1 and K1). Either way its joints are
also named by role (`robots.roles`: left_hip_pitch, ...), which is how gait files name them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import mujoco
import numpy as np

from gaitgen.robots.servo import ServoSettings, add_servo

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class Shape:
    """A collision/visual primitive in its link's frame (sizes as MuJoCo takes them)."""

    kind: Literal["box", "capsule", "sphere"]
    size: tuple[float, ...]
    pos: Vec3 = (0.0, 0.0, 0.0)
    fromto: tuple[float, float, float, float, float, float] | None = None
    rgba: tuple[float, float, float, float] = (0.85, 0.85, 0.88, 1.0)


@dataclass(frozen=True)
class Link:
    name: str
    mass: float
    com: Vec3
    inertia: tuple[float, float, float, float, float, float]  # Ixx Iyy Izz Ixy Ixz Iyz about the CoM
    shapes: tuple[Shape, ...] = ()


@dataclass(frozen=True)
class Joint:
    """A hinge; `origin` is where it sits in the parent link's frame. `fixed` welds the child."""

    name: str
    parent: str
    child: str
    origin: Vec3
    axis: Vec3 = (0.0, 0.0, 1.0)
    lower: float = 0.0
    upper: float = 0.0
    max_torque: float = 0.0
    max_speed: float = 0.0
    stall_torque: float = 0.0  # the motor's stall torque seen at the joint (x reduction); 0 = not known
    fixed: bool = False


@dataclass(frozen=True)
class Foot:
    body: str
    sole_size: Vec3  # full length, width, thickness (m)
    sole_centre: Vec3  # centre of the sole box's *bottom face* in the foot frame
    fsr: tuple[tuple[str, float, float], ...]  # (sensor name, x, y) in the sole plane
    sole_geom: str = ""  # an MJCF robot's own sole box (a table robot's sole is built: "<body>_sole")

    @property
    def sole_name(self) -> str:
        """The sole box's geom name in the robot's model, whichever way the robot was made."""
        return self.sole_geom or f"{self.body}_sole"


@dataclass(frozen=True)
class Physics:
    """Simulation settings, chosen by `benchmarks/timestep.py` (figures in the README)."""

    timestep: float = 0.005
    integrator: str = "implicitfast"
    control_period: float = 0.01
    floor_friction: tuple[float, float, float] = (1.0, 0.005, 0.0001)
    iterations: int = 50
    ls_iterations: int = 10


@dataclass(frozen=True)
class Biped:
    """Everything gaitgen knows about one robot. Joint order = actuator order."""

    name: str
    root: str
    links: tuple[Link, ...]
    joints: tuple[Joint, ...]
    feet: tuple[Foot, Foot]  # left, right
    servo: ServoSettings
    stand_pose: dict[str, float]
    slaved: dict[str, str] = field(default_factory=dict)  # joint -> the joint it equals
    imu_pos: Vec3 = (0.0, 0.0, 0.0)
    gyro_pos: Vec3 = (0.0, 0.0, 0.0)
    physics: Physics = Physics()
    roles: dict[str, str] = field(default_factory=dict)  # role (robots.roles) -> joint
    mjcf: str = ""  # the MJCF file the robot is read from ("" for a table robot)
    free_joint: str = "root"  # the root body's free joint
    servo_joints: dict[str, ServoSettings] = field(default_factory=dict)  # joints whose servo differs
    tau_scale: float = 1.0  # gait files' tau ranges are the Nao's; a bigger robot steps slower
    description: str = ""
    credit: str = ""  # whose robot file it is, under which licence
    digest: str = ""  # sha-256 of the robot file and role map, which a result records
    height: float = 0.0  # m at the zero pose (an MJCF robot's, read once): its tracking camera is framed to it
    flipped: tuple[str, ...] = ()  # joints whose axis gaitgen reverses (a role's sign -1): they bend the Nao's way

    def resolve(self, name: str) -> str:
        """A joint's name from a role (left_knee) or from its own name."""
        return self.roles.get(name, name)

    def servo_of(self, joint: str) -> ServoSettings:
        return self.servo_joints.get(joint, self.servo)

    @property
    def actuated(self) -> tuple[Joint, ...]:
        return tuple(j for j in self.joints if not j.fixed and j.name not in self.slaved)

    @property
    def hinges(self) -> tuple[Joint, ...]:
        return tuple(j for j in self.joints if not j.fixed)

    def joint(self, name: str) -> Joint:
        for joint in self.joints:
            if joint.name == name:
                return joint
        raise KeyError(name)


# Contact filter: robot parts touch only the floor, except that one leg touches the other
# (feet and shins can't pass through each other). See MuJoCo's contype/conaffinity rule.
FLOOR_CONTACT = (1, 1)  # contype, conaffinity of the floor: every robot part touches it
_BODY = (2, 1)
_LEFT_LEG = (2 | 4, 1 | 8)
_RIGHT_LEG = (2 | 8, 1 | 4)
_GEOM_TYPES = {
    "box": mujoco.mjtGeom.mjGEOM_BOX,
    "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE,
    "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
}


def contact_group(biped: Biped, link: str) -> tuple[int, int]:
    """Which contact group a link's shapes are in: walk up from the foot bodies' chains."""
    children = {j.child: j.parent for j in biped.joints}
    for foot, group in zip(biped.feet, (_LEFT_LEG, _RIGHT_LEG)):
        name = foot.body
        chain = []
        while name in children and name != biped.root:
            chain.append(name)
            name = children[name]
        # only the shin and the foot of each leg collide with the other leg
        if link in chain[:3]:
            return group
    return _BODY


def new_spec(name: str) -> mujoco.MjSpec:
    """An empty MjSpec that reads every angle in radians (MJCF's default is degrees)."""
    spec = mujoco.MjSpec()
    spec.modelname = name
    spec.compiler.degree = False
    spec.compiler.autolimits = True
    return spec


def table_spec(biped: Biped, servo: ServoSettings | None = None) -> mujoco.MjSpec:
    """A table robot alone: links, joints, servos, sensors, a tracking camera; no floor, light or options."""
    servo = servo or biped.servo
    spec = new_spec(biped.name)
    links = {link.name: link for link in biped.links}
    bodies = {biped.root: _add_link(spec.worldbody, links[biped.root], (0, 0, 0), biped)}
    bodies[biped.root].add_freejoint(name="root")
    bodies[biped.root].add_site(name="imu", pos=biped.imu_pos, size=[0.005, 0, 0])
    bodies[biped.root].add_site(name="gyro", pos=biped.gyro_pos, size=[0.005, 0, 0])
    for joint in biped.joints:  # parents come before children in the table
        body = _add_link(bodies[joint.parent], links[joint.child], joint.origin, biped)
        bodies[joint.child] = body
        if joint.fixed:
            continue
        body.add_joint(
            name=joint.name,
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=joint.axis,
            range=[joint.lower, joint.upper],
            damping=servo.damping,
            armature=servo.armature,
            frictionloss=servo.frictionloss,
        )
    for foot in biped.feet:
        _add_sole(bodies[foot.body], foot, biped)
    for follower, leader in biped.slaved.items():
        spec.add_equality(
            type=mujoco.mjtEq.mjEQ_JOINT, name1=follower, name2=leader, data=np.r_[0, 1, 0, 0, 0, np.zeros(7)]
        )
    for joint in biped.actuated:
        add_servo(spec, joint, servo)
    add_sensors(spec, biped)
    add_camera(bodies[biped.root], 0.9, 0.35)
    return spec


def add_camera(root: mujoco.MjsBody, distance: float, height: float) -> None:
    """The tracking camera the videos film from, `distance` m out front and right, `height` m up."""
    root.add_camera(
        name="track", mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM, pos=[distance, -distance, height],
        xyaxes=[0.7071, 0.7071, 0, -0.15, 0.15, 0.98],
    )


def _add_link(parent: mujoco.MjsBody, link: Link, origin: Vec3, biped: Biped) -> mujoco.MjsBody:
    body = parent.add_body(name=link.name, pos=origin)
    body.explicitinertial = True
    body.mass = link.mass
    body.ipos = link.com
    body.fullinertia = link.inertia
    contype, conaffinity = contact_group(biped, link.name)
    for index, shape in enumerate(link.shapes):
        geom = body.add_geom(
            name=f"{link.name}_{index}", type=_GEOM_TYPES[shape.kind], rgba=shape.rgba,
            contype=contype, conaffinity=conaffinity, mass=0, condim=3,
        )
        geom.size[: len(shape.size)] = shape.size
        if shape.fromto is not None:
            geom.fromto = shape.fromto
        else:
            geom.pos = shape.pos
    return body


def _add_sole(body: mujoco.MjsBody, foot: Foot, biped: Biped) -> None:
    """The sole box, and the FSR sites (`add_fsr_sites`)."""
    length, width, thickness = foot.sole_size
    cx, cy, bottom = foot.sole_centre
    contype, conaffinity = contact_group(biped, foot.body)
    body.add_geom(
        name=foot.sole_name, type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[length / 2, width / 2, thickness / 2], pos=[cx, cy, bottom + thickness / 2],
        rgba=[0.3, 0.3, 0.35, 1], contype=contype, conaffinity=conaffinity, mass=0, condim=3,
    )
    add_fsr_sites(body, foot)


def add_fsr_sites(body: mujoco.MjsBody, foot: Foot) -> None:
    """One touch site per FSR covering that FSR's quadrant of the sole.

    MuJoCo puts box-plane contacts at the sole's corners, so each sensor sums the normal
    force of the contacts in its quadrant: together the four see the whole foot's load.
    """
    length, width, _ = foot.sole_size
    cx, cy, bottom = foot.sole_centre
    margin = 0.01
    for name, x, y in foot.fsr:
        sx, sy = np.sign(x - cx), np.sign(y - cy)
        hx, hy = length / 4 + margin / 2, width / 4 + margin / 2
        body.add_site(
            name=name, type=mujoco.mjtGeom.mjGEOM_BOX, size=[hx, hy, 0.01],
            pos=[cx + sx * hx, cy + sy * hy, bottom], rgba=[0.9, 0.5, 0.1, 0.0],
        )


def add_sensors(spec: mujoco.MjSpec, biped: Biped) -> None:
    """The IMU (at the sites "imu" and "gyro"), the FSRs and the joint angles, under gaitgen's names."""
    site = mujoco.mjtObj.mjOBJ_SITE
    spec.add_sensor(name="accelerometer", type=mujoco.mjtSensor.mjSENS_ACCELEROMETER, objtype=site, objname="imu")
    spec.add_sensor(name="gyro", type=mujoco.mjtSensor.mjSENS_GYRO, objtype=site, objname="gyro")
    spec.add_sensor(name="orientation", type=mujoco.mjtSensor.mjSENS_FRAMEQUAT, objtype=site, objname="imu")
    for foot in biped.feet:
        for name, _, _ in foot.fsr:
            spec.add_sensor(name=name, type=mujoco.mjtSensor.mjSENS_TOUCH, objtype=site, objname=name)
    for joint in biped.hinges:
        spec.add_sensor(
            name=f"q_{joint.name}", type=mujoco.mjtSensor.mjSENS_JOINTPOS,
            objtype=mujoco.mjtObj.mjOBJ_JOINT, objname=joint.name,
        )
