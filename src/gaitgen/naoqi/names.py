"""Joint and chain names as NAOqi spells them, resolved to the simulated robot's hinges.

NAOqi accepts a joint name, a chain ("Head", "LArm", "RArm", "LLeg", "RLeg"), "Body", or a list
of these, everywhere it takes `names`; values may be one number for all or one per joint.
An unknown name raises `NaoqiError`, which the services send as a failed call: the client sees
a RuntimeError with exactly the message, e.g. "ALMotion::setAngles: unknown joint name LToe"
(NAOqi's own wording was not available here; the type and the joint's name are what matter).
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np

from gaitgen.errors import UsageError
from gaitgen.robots import RobotModel

URL = re.compile(r"^tcp://[A-Za-z0-9.\-]+:(\d{1,5})$")
CHAINS = ("Head", "LArm", "LLeg", "RLeg", "RArm")


class NaoqiError(Exception):
    """A call NAOqi refuses; its message is what the client's RuntimeError says."""


def chain_of(joint: str) -> str:
    if joint.startswith("Head"):
        return "Head"
    limb = "Leg" if any(part in joint for part in ("Hip", "Knee", "Ankle")) else "Arm"
    return joint[0] + limb


class BodyNames:
    """The robot's hinges (RHipYawPitch included) in NAOqi's "Body" order and its chains.

    `actuator(names)` maps each name to the motor driving it: RHipYawPitch -> LHipYawPitch's
    motor, since the two are one motor on the Nao.
    """

    def __init__(self, robot: RobotModel) -> None:
        hinges = [j.name for j in robot.biped.hinges]
        self.chains = {chain: [j for j in hinges if chain_of(j) == chain] for chain in CHAINS}
        self.body = [j for chain in CHAINS for j in self.chains[chain]]
        motors = {name: i for i, name in enumerate(robot.joint_names)}
        slaved = robot.biped.slaved
        self._motor = {j: motors[slaved.get(j, j)] for j in self.body}

    def get(self, method: str, name: str) -> list[str]:
        """getBodyNames: a chain, "Body", or one joint (itself); anything else is refused."""
        return self.joints(method, name)

    def joints(self, method: str, names: Any) -> list[str]:
        """Joint names of `names` (a name or a list; chains expanded), in the order given."""
        if isinstance(names, str):
            names = [names]
        if not isinstance(names, (list, tuple)) or not names:
            raise NaoqiError(f"ALMotion::{method}: names must be a joint or chain name or a list of them")
        out: list[str] = []
        for name in names:
            if name == "Body":
                out += self.body
            elif name in self.chains:
                out += self.chains[name]
            elif name in self._motor:
                out.append(name)
            else:
                raise NaoqiError(f"ALMotion::{method}: unknown joint name {name}")
        return out

    def motors(self, joints: list[str]) -> np.ndarray:
        return np.array([self._motor[j] for j in joints], dtype=int)


def values(method: str, joints: list[str], given: Any) -> np.ndarray:
    """One float per joint from a number or a list of the joints' length (NAOqi's rule)."""
    if isinstance(given, (int, float)) and not isinstance(given, bool):
        return np.full(len(joints), float(given))
    if isinstance(given, (list, tuple)) and len(given) == 1 and len(joints) > 1:
        return np.full(len(joints), _number(method, given[0]))
    if isinstance(given, (list, tuple)) and len(given) == len(joints):
        return np.array([_number(method, v) for v in given])
    raise NaoqiError(f"ALMotion::{method}: {len(joints)} joints but the values are {given!r}")


def _number(method: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
        raise NaoqiError(f"ALMotion::{method}: {value!r} is not a number")
    return float(value)


def plain(value: Any) -> Any:
    """numpy values as plain Python (qi cannot send numpy)."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.generic):
        return value.item()
    return value


def check_url(url: str) -> str:
    match = URL.match(url)
    if match is None or not 0 < int(match.group(1)) < 65536:
        raise UsageError(f"a URL must be tcp://HOST:PORT, got {url}")
    return url
