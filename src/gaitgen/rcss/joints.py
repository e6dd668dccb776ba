"""The three names of each joint, read from the robot file the server itself loads.

rcssservermj names a joint three ways: the robot file's joint ("Left_Hip_Pitch", what gaitgen
uses), its jointpos sensor (the perception's `(HJ (n q_llj1) ...)`) and its actuator triple
`lle1_tau`/`lle1_pos`/`lle1_vel` (the action `(lle1 q dq kp kd tau)`). Reading the map from the
robot.xml of the installed rcsssmj (the same release as the server's venv) keeps the three in
step without a table of our own. The file is found with `importlib.util.find_spec`, which does
not import the package: gaitgen's venv reads rcsssmj's data files, never its code.
"""

from __future__ import annotations

import importlib.util
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from gaitgen.errors import UsageError

SETUP_HINT = "run scripts/rcss-server-env.sh"


@dataclass(frozen=True)
class JointMap:
    """A robot's hinge joints in the robot file's sensor order, with their sensor and actuator names."""

    robot: str
    joints: tuple[str, ...]
    sensor_to_joint: dict[str, str]
    joint_to_actuator: dict[str, str]
    ranges: dict[str, tuple[float, float]]  # rad, from the file's `range` (compiler angle="radian")
    torso_height: float  # m, the torso body's pos z: where the server drops (beams) the robot

    def actuator(self, joint: str) -> str:
        """The action's name for a joint; an unknown joint is a UsageError naming the known ones."""
        try:
            return self.joint_to_actuator[joint]
        except KeyError:
            raise UsageError(f"{self.robot} has no joint {joint!r} (joints: {', '.join(self.joints)})") from None


def robots_dir() -> Path:
    """rcsssmj's resources/robots in this interpreter's site-packages (the package is not imported)."""
    spec = importlib.util.find_spec("rcsssmj")
    if spec is None or not spec.submodule_search_locations:
        raise UsageError(f"the rcsssmj package (the server's robot files) is not installed here: {SETUP_HINT}")
    return Path(next(iter(spec.submodule_search_locations))) / "resources" / "robots"


def robot_file(robot: str) -> Path:
    """The robot.xml the server loads for `(init <robot> ...)`."""
    base = robots_dir()
    path = base / robot / "robot.xml"
    if not path.is_file():
        known = sorted(p.name for p in base.iterdir() if (p / "robot.xml").is_file())
        raise UsageError(f"rcssservermj has no robot {robot!r} (robots: {', '.join(known)})")
    return path


def load_joint_map(robot: str = "T1", path: Path | None = None) -> JointMap:
    """The joint map of `robot` from its robot.xml (or from `path`, a robot file of the same form)."""
    file = path if path is not None else robot_file(robot)
    try:
        root = ET.parse(file).getroot()
    except (OSError, ET.ParseError) as error:
        raise UsageError(f"cannot read the robot file {file}: {error}") from None
    ranges: dict[str, tuple[float, float]] = {}
    for joint in root.iter("joint"):
        name, span = joint.get("name"), joint.get("range")
        if name and span:
            low, high = (float(v) for v in span.split())
            ranges[name] = (low, high)
    sensors: dict[str, str] = {}
    for sensor in root.iterfind("sensor/jointpos"):
        name, joint_name = sensor.get("name"), sensor.get("joint")
        if name and joint_name:
            sensors[name] = joint_name
    actuators: dict[str, str] = {}
    for actuator in root.iterfind("actuator/*"):
        name, joint_name = actuator.get("name", ""), actuator.get("joint")
        if joint_name and name.endswith("_pos"):
            actuators[joint_name] = name.removesuffix("_pos")
    joints = tuple(sensors.values())
    missing = [j for j in joints if j not in actuators]
    if not joints or missing:
        raise UsageError(f"{file}: no jointpos sensors, or joints without a <name>_pos actuator: {missing}")
    torso = root.find("worldbody/body")
    height = float(torso.get("pos", "0 0 0").split()[2]) if torso is not None else 0.0
    return JointMap(robot, joints, sensors, actuators, {j: ranges.get(j, (-3.14, 3.14)) for j in joints}, height)
