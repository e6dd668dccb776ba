"""The gait file: a TOML table of which joints oscillate, how they connect, the gene ranges.

A gait file is shipped in this folder or given as a path; `load_gait` reads and checks it.
The genes it implies for each oscillator model, and the CPG they build, are `gaitgen.gaits.genes`.
"""

from __future__ import annotations

import math
import tomllib
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from gaitgen.cpg import Connection
from gaitgen.errors import UsageError
from gaitgen.gaits.command import parse_command
from gaitgen.gaits.gait import Contact, Gait, Reflex
from gaitgen.gaits.robot_fit import check_joints, on_robot
from gaitgen.gaits.schema import check
from gaitgen.gaits.sprint import sprint_factors
from gaitgen.schemas import did_you_mean

if TYPE_CHECKING:
    from gaitgen.robots import RobotModel

NOT_RANGES = ("count", "worst", "ramp_generations", "bump_field", "bump_count")  # [worlds] keys that are not a range


def available() -> list[str]:
    return sorted(p.name.removesuffix(".toml") for p in resources.files("gaitgen.gaits").iterdir() if p.name.endswith(".toml"))


def load_gait(name_or_path: str, robot: RobotModel | None = None) -> Gait:
    """A shipped gait by name, or a TOML file by path, checked (against the robot's joints if given)."""
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        if not path.is_file():
            raise UsageError(f"gait file {name_or_path} not found")
        try:
            text, label = path.read_text(encoding="utf-8"), str(path)
        except (OSError, UnicodeDecodeError) as error:  # a binary or unreadable file: one line, not a traceback
            raise UsageError(f"gait file {path}: cannot read it as text ({error.__class__.__name__}: {error})") from None
    else:
        shipped = resources.files("gaitgen.gaits") / f"{name_or_path}.toml"
        if not shipped.is_file():
            raise UsageError(f"unknown gait {name_or_path!r} (shipped: {', '.join(available())}; or give a .toml path)")
        text, label = shipped.read_text(), name_or_path
    return parse_gait(text, label, robot)


def shipped_text(name: str) -> str:
    """The text of a shipped gait file (to copy from)."""
    shipped = resources.files("gaitgen.gaits") / f"{name}.toml"
    if not shipped.is_file():
        raise UsageError(f"unknown gait {name!r} (shipped: {', '.join(available())})")
    return shipped.read_text()


def parse_gait(text: str, label: str, robot: RobotModel | None = None) -> Gait:
    """A gait from TOML text (a shipped file, a user's file, or the copy inside a best.json).

    The schema first (`gaits.schema`: tables, keys, types), then what ties keys together and, if a
    robot is given, the gait on that robot (`gaits.robot_fit`); every mistake is one line naming the
    file and the key.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise UsageError(f"gait {label}: not valid TOML ({error})") from None
    check(data, label)
    if robot is not None:
        check_joints(data["network"]["joints"], label, robot)
    _check_joints(data, label)
    gait = _parse(data, text, f"gait {label}: ")
    _validate(gait, label)
    return gait if robot is None else on_robot(gait, data, label, robot)


def _range(value: list[float], field: str) -> tuple[float, float]:
    low, high = float(value[0]), float(value[1])
    if not low < high:
        raise UsageError(f"{field}: range is empty or inverted: [{low:g}, {high:g}]")
    return low, high


def _check_joints(data: dict[str, Any], label: str) -> None:
    """Every per-joint key names a joint of network.joints."""
    side, where = data["network"]["joints"], f"gait {label}"
    repeated = sorted({j for j in side if side.count(j) > 1})
    if repeated:
        raise UsageError(f"{where}: network.joints: {repeated[0]} is listed twice")
    for table in ("amplitude", "offset"):
        given = data["genes"][table]
        for joint in given:
            if joint not in side:
                raise UsageError(f"{where}: genes.{table}.{joint}: not a joint of network.joints{did_you_mean(joint, side)}")
        for joint in side:
            if joint not in given:
                raise UsageError(f"{where}: genes.{table}.{joint}: missing (every joint of network.joints needs a range)")
    for joint, (leader, _) in data["genes"].get("offset_follows", {}).items():
        for name in (joint, leader):
            if name not in side:
                raise UsageError(f"{where}: genes.offset_follows.{joint}: {name} is not a joint of network.joints"
                                 f"{did_you_mean(name, side)}")
    for key in ("flip", "unmirrored"):
        for name in data["network"].get(key, ()):
            if name not in side:
                raise UsageError(f"{where}: network.{key}: {name} is not a joint of network.joints{did_you_mean(name, side)}")
    for k, connection in enumerate(data["network"].get("connection", ())):
        for name in connection["joints"]:
            if name not in side:
                raise UsageError(f"{where}: network.connection[{k}].joints: {name} is not a joint of network.joints "
                                 f"(in-leg connections join joints of one side; across the legs use [[network.cross]])")



def _parse(data: dict[str, Any], source: str, where: str) -> Gait:
    network, genes, fitness, worlds = data["network"], data["genes"], data.get("fitness", {}), data.get("worlds", {})
    side = tuple(network["joints"])
    return Gait(
        name=str(data["name"]),
        description=str(data.get("description", "")),
        target=(float(data["target"][0]), float(data["target"][1])) if "target" in data else (1.0, 0.0),
        side_joints=side,
        mirror=bool(network.get("mirror", False)),
        mirror_phase=float(network.get("mirror_phase", math.pi)),
        flip=tuple(network.get("flip", ())),
        alpha=float(network.get("alpha", 1.0)),
        connections=tuple((c["joints"][0], c["joints"][1]) for c in network.get("connection", ())),
        cross=tuple(
            Connection(c["joints"][0], c["joints"][1], float(c.get("a", 0.0)), float(c.get("b", 0.0)))
            for c in network.get("cross", ())
        ),
        tau_range=_range(genes["tau"], f"{where}genes.tau"),
        coupling_range=_range(genes.get("coupling", [-1.0, 1.0]), f"{where}genes.coupling"),
        amplitude_ranges={j: _range(genes["amplitude"][j], f"{where}genes.amplitude.{j}") for j in side},
        offset_ranges={j: _range(genes["offset"][j], f"{where}genes.offset.{j}") for j in side},
        offset_follows={j: (str(rule[0]), float(rule[1])) for j, rule in genes.get("offset_follows", {}).items()},
        source=source,
        heading_weight=float(fitness.get("heading_weight", 0.0)),
        unmirrored=tuple(network.get("unmirrored", ())),
        turn={"left": 1.0, "right": -1.0}.get(fitness.get("turn", ""), 0.0),
        drift_weight=float(fitness.get("drift_weight", 0.0)),
        max_drift_share=float(fitness["max_drift_share"]) if "max_drift_share" in fitness else None,
        must_stop=bool(fitness.get("must_stop", False)),
        mirror_phase_range=_range(genes["mirror_phase"], f"{where}genes.mirror_phase") if "mirror_phase" in genes else None,
        sprint=sprint_factors(data.get("sprint"), where),
        worlds=int(worlds.get("count", 1)), worlds_worst=int(worlds.get("worst", 0)),
        worlds_ramp=int(worlds.get("ramp_generations", 0)),
        world_ranges=tuple((key, _range(value, f"{where}worlds.{key}") if value[0] != value[1] else
                            (float(value[0]), float(value[1])))
                           for key, value in worlds.items() if key not in NOT_RANGES),
        bump_field=str(worlds.get("bump_field", "strip")),
        bump_count=int(worlds["bump_count"]) if "bump_count" in worlds else None,
        contact=_contact(data.get("feedback", {}).get("contact"), where),
        command=parse_command(data.get("command"), side, where),
        reflexes=tuple(_reflex(rule, f"{where}feedback.reflex[{k}]")
                       for k, rule in enumerate(data.get("feedback", {}).get("reflex", ()))),
    )


def _contact(table: dict[str, Any] | None, where: str) -> Contact | None:
    return None if table is None else Contact(*(_range(table[k], f"{where}feedback.contact.{k}") for k in ("gain", "phase")))


def _reflex(rule: dict[str, Any], where: str) -> Reflex:
    joints = tuple(rule["joints"])
    signs = tuple(float(v) for v in rule.get("signs", [1] * len(joints)))
    if len(signs) != len(joints):
        raise UsageError(f"{where}.signs: one sign a joint ({len(joints)}), got {len(signs)}")
    return Reflex(rule["signal"], joints, signs, _range(rule["gain"], f"{where}.gain"), float(rule.get("filter_s", 0.0)))


def _validate(gait: Gait, label: str) -> None:
    if not np.linalg.norm(gait.target) > 0:
        raise UsageError(f"gait {label}: target: must be a non-zero [x, y] direction")
    data = gait.to_dict()
    if ("target" in data) == bool(gait.turn):
        raise UsageError(f"gait {label}: give either target (a walk's direction) or fitness.turn (a turning gait), "
                         f"{'not both' if gait.turn else 'one of them'}")
    if gait.must_stop and gait.command is not None:
        raise UsageError(f"gait {label}: fitness.must_stop: a walk engine stops on its (0, 0, 0) command, not a soft stop")
    for key, value in (("genes.mirror_phase", gait.mirror_phase_range), ("network.unmirrored", gait.unmirrored)):
        if value and not gait.mirror:
            raise UsageError(f"gait {label}: {key}: only means something with network.mirror = true")
    try:
        gait.network  # builds the mirror: a joint without one is an error here
    except ValueError as error:
        raise UsageError(f"gait {label}: network: {error}") from None
    for joint, (leader, _) in gait.offset_follows.items():
        if leader in gait.offset_follows:
            raise UsageError(f"gait {label}: genes.offset_follows.{joint}: follows {leader}, which follows another joint")
