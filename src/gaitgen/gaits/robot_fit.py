"""A gait on a robot: its joint names resolved (by role or the robot's own), its ranges fitted.

A gait file's gene ranges are written for the reference robot, the Nao. On another robot:
- tau ranges scale by the robot's `tau_scale` (its role map's [gait] table: a longer leg swings slower);
- offset ranges are cut to what the robot's joints reach (the T1's ankle pitch stops at -0.87 rad,
  the Nao's at -1.19), a follower's (offset_follows) so that with its leader's it stays inside;
- a gait file may give any range for one robot in a `[robot.<name>]` table (tau, amplitude, offset),
  its heading penalty (`heading_weight`: a robot whose heading drifts more over 30 s than a
  10 s training episode shows), the drift a champion may show (`max_drift_share`) and whether it
  must be able to stop (`must_stop`).
Then every joint must be the robot's and every offset within its joint's range (on the Nao a
range outside is the file's mistake); each mistake is one line.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

from gaitgen.errors import UsageError
from gaitgen.gaits.gait import Gait, offset_interval
from gaitgen.schemas import did_you_mean

if TYPE_CHECKING:
    from gaitgen.robots import RobotModel


def on_robot(gait: Gait, data: dict[str, Any], label: str, robot: RobotModel) -> Gait:
    """`gait` as it runs on `robot`: ranges fitted, names checked against its joints."""
    where = f"gait {label}"
    own = data.get("robot", {}).get(robot.biped.name, {})
    for table in ("amplitude", "offset"):
        for joint in own.get(table, {}):
            if joint not in gait.side_joints:
                raise UsageError(f"{where}: robot.{robot.biped.name}.{table}.{joint}: not a joint of network.joints"
                                 f"{did_you_mean(joint, gait.side_joints)}")
    scale = robot.biped.tau_scale
    tau = tuple(own["tau"]) if "tau" in own else (gait.tau_range[0] * scale, gait.tau_range[1] * scale)
    fitted = dataclasses.replace(
        gait,
        tau_range=(float(tau[0]), float(tau[1])),
        amplitude_ranges={**gait.amplitude_ranges, **{j: tuple(map(float, r)) for j, r in own.get("amplitude", {}).items()}},
        offset_ranges={**gait.offset_ranges, **{j: tuple(map(float, r)) for j, r in own.get("offset", {}).items()}},
        heading_weight=float(own.get("heading_weight", gait.heading_weight)),
        max_drift_share=float(own["max_drift_share"]) if "max_drift_share" in own else gait.max_drift_share,
        must_stop=bool(own.get("must_stop", gait.must_stop)),
    )
    if fitted.must_stop and fitted.command is not None:
        raise UsageError(f"{where}: robot.{robot.biped.name}.must_stop: a walk engine stops on its (0, 0, 0) command")
    if robot.biped.mjcf:  # not the reference robot: offsets cut to its joints' reach
        fitted = dataclasses.replace(fitted, offset_ranges=_reachable(fitted, robot, set(own.get("offset", {})), where))
    _check(fitted, where, robot)
    return fitted


def _reachable(gait: Gait, robot: RobotModel, given: set[str], where: str) -> dict[str, tuple[float, float]]:
    """Each offset range cut so that the offset (with its leader's, for a follower) stays in the joint's range."""
    limits = dict(zip(robot.joint_names, zip(robot.ctrl_low, robot.ctrl_high)))
    ranges = dict(gait.offset_ranges)
    for joint in sorted(gait.side_joints, key=lambda j: j in gait.offset_follows):  # leaders first
        if joint in given:
            continue
        lower, upper = limits[robot.biped.resolve(joint)]
        leader, factor = gait.offset_follows.get(joint, (joint, 0.0))
        ends = [factor * v for v in ranges[leader]] if leader != joint else [0.0]
        low, high = max(ranges[joint][0], lower - min(ends)), min(ranges[joint][1], upper - max(ends))
        if not low < high:
            raise UsageError(f"{where}: genes.offset.{joint}: no offset in its range reaches into the joint's range "
                             f"[{lower:.4g}, {upper:.4g}] on {robot.biped.name} (give one in [robot.{robot.biped.name}])")
        ranges[joint] = (float(low), float(high))
    return ranges


def check_joints(joints: list[str], label: str, robot: RobotModel) -> None:
    """network.joints are the robot's (by role or name): checked first, before the tables that name them."""
    names, resolve = robot.joint_names, robot.biped.resolve
    for joint in joints:
        if resolve(joint) not in names:
            valid = (*names, *robot.biped.roles)
            raise UsageError(f"gait {label}: network.joints: {joint} is not a joint of {robot.biped.name}"
                             f"{did_you_mean(joint, valid)}")


def _check(gait: Gait, where: str, robot: RobotModel) -> None:
    names, resolve, name = robot.joint_names, robot.biped.resolve, robot.biped.name
    unknown = [j for j in gait.network.joints if resolve(j) not in names]
    if unknown:
        raise UsageError(f"{where}: {unknown[0]} (the mirror of a joint in network.joints) is not a joint of {name}")
    for k, reflex in enumerate(gait.reflexes):
        for joint in reflex.joints:
            if resolve(joint) not in names:
                raise UsageError(f"{where}: feedback.reflex[{k}].joints: {joint} is not a joint of {name}"
                                 f"{did_you_mean(joint, names)}")
    limits = dict(zip(names, zip(robot.ctrl_low, robot.ctrl_high)))
    for joint in sorted(gait.side_joints, key=lambda j: j in gait.offset_follows):  # a leader's own range first
        low, high = offset_interval(gait, joint)
        lower, upper = limits[resolve(joint)]
        if low < lower - 1e-9 or high > upper + 1e-9:
            relative = " (with its offset_follows rule)" if joint in gait.offset_follows else ""
            raise UsageError(f"{where}: genes.offset.{joint}: offsets [{low:.4g}, {high:.4g}]{relative} reach "
                             f"outside the joint's range [{lower:.4g}, {upper:.4g}] on {name} (a [robot.{name}] "
                             f"table can give it its own range)")

