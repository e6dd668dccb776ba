"""One cycle's perception from rcssservermj, in SI units and the robot file's joint names.

The server writes (rcsssmj 0.2.1, `sim/simulation.py` and `sim/perceptions.py`), every 20 ms cycle:

    (time (now 438.63))                                   sim time, s, truncated to 0.01
    (GS (t 0.0)(pm BeforeKickOff)(tl gaitgen)(sl 0)(sr 0)) play time s, play mode, teams, score
    (quat (n torso_quat) (q 0.707 0.0 0.0 -0.707))         framequat sensors: w x y z, 3 digits
    (pos (n torso_pos) (p -3.0 21.0 0.673))               framepos sensors: world m, 3 digits
    (GYR (n torso_gyro) (rt 0.0 0.0 0.0))                 deg/s, 2 digits (converted to rad/s here)
    (ACC (n torso_acc) (a 0.0 -0.0 9.81))                 m/s^2, 2 digits
    (HJ (n q_llj1)(ax -11.46)(vx 0.0))                    per joint: deg and deg/s, 2 digits (-> rad)
    (TCH n <name> val <0|1>)                               touch sensors (the T1 has none)
    (See ...) every 2nd cycle, (MIC ...) when someone spoke  ignored here

`torso_pos`/`torso_quat` are ground truth (the robot file says so): gaitgen's distance walked.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

from gaitgen.rcss.joints import JointMap
from gaitgen.rcss.sexp import Node, SExpError, child, floats, parse

Vec3 = tuple[float, float, float]


class RcssProtocolError(ConnectionError):
    """The server sent something this link does not understand (the message says what)."""


@dataclass(frozen=True)
class Perception:
    """What the agent perceives in one cycle (angles in rad, rates in rad/s, positions in m)."""

    time: float  # s, the server's simulation time (it runs before any agent joins: use differences)
    play_mode: str
    play_time: float  # s, the game clock (stands still in BeforeKickOff)
    joints: dict[str, float]  # rad, by the robot file's joint name
    joint_velocities: dict[str, float]  # rad/s
    gyro: Vec3 | None  # rad/s, torso frame
    accelerometer: Vec3 | None  # m/s^2, torso frame (reads +9.81 up when still)
    torso_pos: Vec3 | None  # m, world frame, ground truth
    torso_quat: tuple[float, float, float, float] | None  # w x y z, world frame
    team_left: str | None = None
    team_right: str | None = None
    positions: dict[str, Vec3] = field(default_factory=dict)  # every framepos sensor
    orientations: dict[str, tuple[float, ...]] = field(default_factory=dict)  # every framequat sensor
    touch: dict[str, int] = field(default_factory=dict)


def parse_perception(message: bytes, joint_map: JointMap) -> Perception:
    """A perception message; a message without `(time ...)` or with an unknown joint raises RcssProtocolError."""
    text = message.decode("utf-8", "replace")
    try:
        return _parse(parse(text), joint_map)
    except (SExpError, IndexError, KeyError) as error:
        raise RcssProtocolError(f"unexpected perception from the server ({error}): {_head(text)}") from None


def _parse(nodes: list[Node], joint_map: JointMap) -> Perception:
    time = None
    mode, clock, left, right = "", 0.0, None, None
    joints: dict[str, float] = {}
    rates: dict[str, float] = {}
    gyro = acc = None
    positions: dict[str, Vec3] = {}
    orientations: dict[str, tuple[float, ...]] = {}
    touch: dict[str, int] = {}
    for node in nodes:
        head = node[0] if node else None
        if head == "time":
            now = child(node, "now")
            time = floats(now)[0] if now else None
        elif head == "GS":
            mode = str((child(node, "pm") or ["pm", ""])[1])
            clock = floats(child(node, "t") or ["t", "0"])[0]
            left = _word(tl) if (tl := child(node, "tl")) else None
            right = _word(tr) if (tr := child(node, "tr")) else None
        elif head == "HJ":
            name = _word(child(node, "n"))
            joint = joint_map.sensor_to_joint[name]  # KeyError -> protocol error naming it
            joints[joint] = math.radians(floats(child(node, "ax") or ["ax", "nan"])[0])
            vx = child(node, "vx")
            if vx is not None:
                rates[joint] = math.radians(floats(vx)[0])
        elif head == "GYR" and gyro is None:
            gyro = _vec3(child(node, "rt"), math.radians)
        elif head == "ACC" and acc is None:
            acc = _vec3(child(node, "a"), float)
        elif head == "pos":
            positions[_word(child(node, "n"))] = _vec3(child(node, "p"), float)
        elif head == "quat":
            orientations[_word(child(node, "n"))] = floats(child(node, "q") or ["q"])
        elif head == "TCH" and len(node) >= 5:
            touch[str(node[2])] = int(float(str(node[4])))
        elif head in ("error", "syn") and len(nodes) == 1:
            raise SExpError(f"the server sent ({head}) instead of a perception")
    if time is None:
        raise SExpError("no (time (now ...))")
    pos = positions.get("torso_pos", next(iter(positions.values()), None))
    quat = orientations.get("torso_quat", next(iter(orientations.values()), None))
    return Perception(
        time=time,
        play_mode=mode,
        play_time=clock,
        joints=joints,
        joint_velocities=rates,
        gyro=gyro,
        accelerometer=acc,
        torso_pos=pos,
        torso_quat=tuple(quat) if quat is not None and len(quat) == 4 else None,  # type: ignore[arg-type]
        team_left=left,
        team_right=right,
        positions=positions,
        orientations=orientations,
        touch=touch,
    )


def _word(node: Node | None) -> str:
    if node is None or len(node) < 2 or not isinstance(node[1], str):
        raise SExpError(f"expected (<key> <word>), got {node!r}")
    return node[1]


def _vec3(node: Node | None, convert: Callable[[float], float]) -> Vec3:
    values = floats(node or [""])
    if len(values) != 3:
        raise SExpError(f"expected 3 numbers in {node!r}")
    return (convert(values[0]), convert(values[1]), convert(values[2]))


def _head(text: str, limit: int = 120) -> str:
    flat = " ".join(text.split())
    return flat if len(flat) <= limit else flat[:limit] + "..."
