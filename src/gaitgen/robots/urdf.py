"""The robot table as a URDF, for a second physics engine (PyBullet; README "A second physics engine").

The same table `biped.build_spec` turns into MuJoCo becomes URDF text here, so both engines
get the same numbers (masses, centres of mass, full inertias, joint origins, axes, ranges,
motor limits, collision primitives, sole boxes). Choices where URDF differs from MJCF:

- Link frames are the MuJoCo body frames (joint origin in the parent, no rotation), so
  `<origin rpy="0 0 0">` everywhere and the axis is written as the table has it.
- The inertia is written about the CoM (`<inertial><origin>` = the table's CoM) with its
  off-diagonal terms; PyBullet reads it only with `URDF_USE_INERTIA_FROM_FILE`.
- Capsules use Bullet's `<capsule radius length>` extension (not standard URDF: `length` is the
  cylinder part, along the shape's z axis), placed and turned to the table's `fromto`; a
  true capsule keeps contacts the same as MuJoCo's rather than a cylinder and two spheres.
- Welded links (the wrists) are `fixed` joints. The slaved RHipYawPitch stays `revolute`:
  URDF has no joint equality (`<mimic>` is ignored by PyBullet), so the controller drives it
  to LHipYawPitch's command (`gaitgen.engines.pybullet.robot`).
- `effort` = the servo force limit (`servo_force_limit`), `velocity` = its max speed. The servo (kp, damping,
  armature, friction loss) is not in the file: it lives in the controller, so no engine
  applies it twice.
"""

from __future__ import annotations

import math
from xml.sax.saxutils import quoteattr

import numpy as np

from gaitgen.robots.biped import Biped, Foot, Link, Shape
from gaitgen.robots.servo import servo_force_limit


def urdf(biped: Biped) -> str:
    """The URDF text of the robot: root link = `biped.root`, every table link and joint."""
    soles = {foot.body: foot for foot in biped.feet}
    parts = [f'<?xml version="1.0"?>\n<robot name={quoteattr(biped.name)}>']
    for link in biped.links:
        parts.append(_link(link, soles.get(link.name)))
    for joint in biped.joints:
        kind = "fixed" if joint.fixed else "revolute"
        lines = [
            f"  <joint name={quoteattr(joint.name)} type=\"{kind}\">",
            f"    <parent link={quoteattr(joint.parent)}/>",
            f"    <child link={quoteattr(joint.child)}/>",
            f'    <origin xyz="{_v(joint.origin)}" rpy="0 0 0"/>',
        ]
        if not joint.fixed:
            lines.append(f'    <axis xyz="{_v(joint.axis)}"/>')
            lines.append(f'    <limit lower="{joint.lower!r}" upper="{joint.upper!r}" '
                         f'effort="{servo_force_limit(joint, biped.servo)!r}" velocity="{joint.max_speed!r}"/>')
        lines.append("  </joint>")
        parts.append("\n".join(lines))
    parts.append("</robot>\n")
    return "\n".join(parts)


def _link(link: Link, sole: Foot | None) -> str:
    ixx, iyy, izz, ixy, ixz, iyz = link.inertia
    lines = [
        f"  <link name={quoteattr(link.name)}>",
        "    <inertial>",
        f'      <origin xyz="{_v(link.com)}" rpy="0 0 0"/>',
        f'      <mass value="{link.mass!r}"/>',
        f'      <inertia ixx="{ixx!r}" ixy="{ixy!r}" ixz="{ixz!r}" iyy="{iyy!r}" iyz="{iyz!r}" izz="{izz!r}"/>',
        "    </inertial>",
    ]
    for shape in link.shapes:
        lines.append(_collision(shape))
    if sole is not None:
        length, width, thickness = sole.sole_size
        cx, cy, bottom = sole.sole_centre
        lines.append(_collision(Shape("box", (length / 2, width / 2, thickness / 2), pos=(cx, cy, bottom + thickness / 2))))
    lines.append("  </link>")
    return "\n".join(lines)


def _collision(shape: Shape) -> str:
    rpy = (0.0, 0.0, 0.0)
    pos = shape.pos
    if shape.kind == "box":
        geometry = f'<box size="{_v(tuple(2 * s for s in shape.size))}"/>'
    elif shape.kind == "sphere":
        geometry = f'<sphere radius="{shape.size[0]!r}"/>'
    elif shape.kind == "capsule":
        if shape.fromto is None:  # MuJoCo's size form: radius, half-length along z
            radius, half = shape.size[0], shape.size[1]
        else:
            start, end = np.array(shape.fromto[:3]), np.array(shape.fromto[3:])
            radius, half = shape.size[0], float(np.linalg.norm(end - start)) / 2
            pos = tuple(float(c) for c in (start + end) / 2)
            rpy = _rpy_z_to(end - start)
        geometry = f'<capsule radius="{radius!r}" length="{2 * half!r}"/>'
    else:  # pragma: no cover - the table's Shape type allows only these
        raise ValueError(f"no URDF shape for {shape.kind!r}")
    return (f'    <collision>\n      <origin xyz="{_v(pos)}" rpy="{_v(rpy)}"/>\n'
            f"      <geometry>{geometry}</geometry>\n    </collision>")


def _rpy_z_to(direction: np.ndarray) -> tuple[float, float, float]:
    """Roll, pitch, yaw (URDF's fixed-axis x-y-z) of a rotation taking +z onto `direction`."""
    x, y, z = direction / np.linalg.norm(direction)
    pitch = math.atan2(math.hypot(x, y), z)  # tilt off +z ...
    yaw = math.atan2(y, x) if math.hypot(x, y) > 1e-12 else 0.0  # ... towards the direction's azimuth
    return (0.0, pitch, yaw)


def _v(values) -> str:
    return " ".join(repr(float(v)) for v in values)
