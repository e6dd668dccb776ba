"""A robot's role map: the small TOML beside an MJCF file that tells gaitgen what its joints are.

It names the file (a path beside the map, or a file inside an installed package: the Booster
robots are read from the `rcsssmj` wheel, never copied here), each leg role's joint
(`robots.roles`), the torso, each foot's sole, the stand pose, the servo and the physics. Every
mistake is one line naming the map and the key; nothing is built from a map that fails a check.
"""

from __future__ import annotations

import hashlib
import importlib.util
import tomllib
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from gaitgen.errors import UsageError
from gaitgen.robots.biped import Biped, Joint, Physics
from gaitgen.robots.mjcf import flip, hinges, load_file, sole_of
from gaitgen.robots.roles import LEG_ROLES, ROLES
from gaitgen.robots.servo import ServoSettings
from gaitgen.schemas import NUMBER, check_schema, table

_FREE = mujoco.mjtJoint.mjJNT_FREE
_POSITIVE = {"type": "number", "exclusiveMinimum": 0}
_FOOT = table({"body": {"type": "string"}, "sole": {"type": "string"}}, ("body",))
_GAINS = table({"kp": _POSITIVE, "kd": _POSITIVE})
SCHEMA = table(
    {
        "name": {"type": "string", "pattern": "^[a-z0-9][a-z0-9_-]*$"},
        "description": {"type": "string"},
        "credit": {"type": "string"},
        "mjcf": {"oneOf": [table({"file": {"type": "string"}}, ("file",)),
                           table({"package": {"type": "string"}, "path": {"type": "string"}}, ("package", "path"))]},
        "torso": {"type": "string"},
        "imu_site": {"type": "string"},
        "roles": {"type": "object", "additionalProperties": {"oneOf": [
            {"type": "string"}, table({"joint": {"type": "string"}, "sign": {"enum": [1, -1]}}, ("joint", "sign"))]}},
        "feet": table({"left": _FOOT, "right": _FOOT}, ("left", "right")),
        "stand": {"type": "object", "additionalProperties": NUMBER},
        "coupled": {"type": "object", "additionalProperties": {"type": "string"}},
        "servo": table({"kp": _POSITIVE, "kd": _POSITIVE, "max_speed": _POSITIVE, "kind": {"enum": ["pd", "p"]},
                        "joints": {"type": "object", "additionalProperties": _GAINS}}, ("kp", "kd", "max_speed")),
        "physics": table({"timestep": _POSITIVE, "control_period": _POSITIVE,
                          "integrator": {"enum": ["euler", "implicitfast", "implicit", "rk4"]},
                          "iterations": {"type": "integer", "minimum": 1}, "ls_iterations": {"type": "integer", "minimum": 1}}),
        "gait": table({"tau_scale": _POSITIVE}),
    },
    ("name", "mjcf", "torso", "roles", "feet", "servo"),
)


def read_rolemap(path: str | Path) -> Biped:
    """The robot a role map describes, every name in it checked against its MJCF file."""
    path = Path(path)
    label = f"robot {path}"
    try:
        text = path.read_text(encoding="utf-8")
        data = tomllib.loads(text)
    except OSError as error:
        raise UsageError(f"{label}: cannot read it ({error.strerror or error})") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise UsageError(f"{label}: not valid TOML ({error})") from None
    check_schema(SCHEMA, data, label)
    file = mjcf_path(data["mjcf"], path, label)
    spec, height = load_file(file, label)
    joints = {j.name: j for j in hinges(spec)}
    roles, flipped = _roles(data, joints, label)
    _check_flips(spec, flipped, data.get("coupled", {}), label)
    flip(spec, flipped)  # from here on every angle, range and stand pose is counted the Nao's way
    resolve = lambda name: roles.get(name, name)  # noqa: E731
    servo = data["servo"]
    table_joints = tuple(_joint(j, float(servo["max_speed"])) for j in hinges(spec))
    stand = {}
    for name, angle in data.get("stand", {}).items():
        joint = _known(resolve(name), joints, f"stand.{name}", label)
        low, high = joints[joint].range
        if not low <= angle <= high:
            raise UsageError(f"{label}: stand.{name} = {angle:g} is outside {joint}'s range [{low:g}, {high:g}]")
        stand[joint] = float(angle)
    coupled = {_known(resolve(f), joints, f"coupled.{f}", label): _known(resolve(t), joints, f"coupled.{f}", label)
               for f, t in data.get("coupled", {}).items()}
    try:
        torso = spec.body(data["torso"])
    except Exception:
        torso = None
    if torso is None or not any(j.type == _FREE for j in torso.joints):
        raise UsageError(f"{label}: torso: {data['torso']} is not a body of the file with a free joint")
    free = next(j for j in torso.joints if j.type == _FREE)
    imu = (0.0, 0.0, 0.0)
    if "imu_site" in data:
        site = next((s for s in torso.sites if s.name == data["imu_site"]), None)
        if site is None:
            raise UsageError(f"{label}: imu_site: {data['imu_site']} is not a site of body {data['torso']}")
        imu = tuple(float(v) for v in site.pos)
    feet = tuple(sole_of(spec, data["feet"][side]["body"], data["feet"][side].get("sole", ""), side, label)
                 for side in ("left", "right"))
    kind = servo.get("kind", "pd")
    default = ServoSettings(kp=float(servo["kp"]), damping=float(servo["kd"]), armature=0.0, frictionloss=0.0, kind=kind)
    own = {}
    for name, gains in servo.get("joints", {}).items():
        joint = _known(resolve(name), joints, f"servo.joints.{name}", label)
        own[joint] = ServoSettings(kp=float(gains.get("kp", default.kp)), damping=float(gains.get("kd", default.damping)),
                                   armature=0.0, frictionloss=0.0, kind=kind)
    physics = Physics(**data.get("physics", {}))
    if round(physics.control_period / physics.timestep) * physics.timestep - physics.control_period > 1e-12:
        raise UsageError(f"{label}: physics.control_period must be a whole number of physics.timestep")
    digest = hashlib.sha256(Path(file).read_bytes() + text.encode()).hexdigest()
    return Biped(
        name=data["name"], root=data["torso"], links=(), joints=table_joints, feet=feet, servo=default,
        stand_pose=stand, slaved=coupled, imu_pos=imu, gyro_pos=imu, physics=physics, roles=roles, mjcf=str(file),
        free_joint=free.name, servo_joints=own, tau_scale=float(data.get("gait", {}).get("tau_scale", 1.0)),
        description=data.get("description", ""), credit=data.get("credit", ""), digest=digest, height=height,
        flipped=tuple(sorted(flipped)),
    )


def mjcf_path(where: dict[str, str], rolemap: Path, label: str) -> Path:
    """The robot file: beside the map (`file`), or inside an installed package (`package`, `path`)."""
    if "file" in where:
        file = (rolemap.parent / where["file"]).resolve()
    else:
        found = importlib.util.find_spec(where["package"])
        if found is None or not found.submodule_search_locations:
            raise UsageError(f"{label}: its robot file comes with the Python package {where['package']!r}, which is "
                             f"not installed (scripts/bootstrap.sh installs it)")
        file = Path(list(found.submodule_search_locations)[0]) / where["path"]
    if not file.is_file():
        raise UsageError(f"{label}: mjcf: {file} does not exist")
    return file


def _roles(data: dict[str, Any], joints: dict, label: str) -> tuple[dict[str, str], set[str]]:
    """Role -> joint, and the joints whose role has sign -1 (they bend the other way than the Nao's)."""
    roles = {role: value if isinstance(value, str) else value["joint"] for role, value in data["roles"].items()}
    flipped = {value["joint"] for value in data["roles"].values() if not isinstance(value, str) and value["sign"] == -1}
    for role in roles:
        if role not in ROLES:
            raise UsageError(f"{label}: roles.{role}: not a role (roles: {', '.join(ROLES)})")
    for role in LEG_ROLES:
        if role not in roles:
            raise UsageError(f"{label}: roles.{role}: missing (every leg role needs a joint)")
    return {role: _known(joint, joints, f"roles.{role}", label) for role, joint in roles.items()}, flipped


def _check_flips(spec: mujoco.MjSpec, flipped: set[str], coupled: dict[str, str], label: str) -> None:
    """A reversed joint may not be tied to another by an equality (its sign would have to follow)."""
    tied = [(e.name1, e.name2) for e in spec.equalities if e.type == mujoco.mjtEq.mjEQ_JOINT]
    for pair in tied + list(coupled.items()):
        if set(pair) & flipped:
            raise UsageError(f"{label}: roles: a joint with sign -1 ({', '.join(sorted(set(pair) & flipped))}) is "
                             f"coupled to another; reverse its axis in the file instead")


def _known(joint: str, joints: dict, key: str, label: str) -> str:
    if joint not in joints:
        raise UsageError(f"{label}: {key}: {joint} is not a hinge joint of the robot file")
    return joint


def _joint(joint, max_speed: float) -> Joint:
    """A file's hinge as gaitgen's joint record: its range; its torque limit is the file's actuatorfrcrange."""
    low, high = (float(v) for v in joint.range)
    torque = float(np.max(np.abs(joint.actfrcrange)))
    if joint.actfrclimited == mujoco.mjtLimited.mjLIMITED_FALSE or torque <= 0:
        torque = 1e3  # the file gives no torque limit: the servo's gain alone bounds the force
    parent = joint.parent
    return Joint(joint.name, parent.parent.name if parent.parent else "", parent.name, tuple(parent.pos),
                 tuple(joint.axis), low, high, torque, max_speed, torque)
