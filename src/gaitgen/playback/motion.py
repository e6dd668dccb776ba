"""Webots `.motion` keyframe files: read, write, and play one as a controller (export: `playback.export`).

The format (Webots' `Motion` class): a header `#WEBOTS_MOTION,V1.0,<joint names>`, then one
row a pose, `mm:ss:mmm,<pose name>,<angle per joint>` (radians); a cell `*` leaves that joint
where the previous pose put it.

As a controller a motion is played the way Webots plays a looping motion: the pose times are
when the joints reach each pose, the joints move linearly in between (sampled at the 10 ms
control ticks), and after the last pose it starts again (before a first pose later than 0 the
joints move from the last pose towards it). Joints not in the file hold the stand pose, and a
motion that does not start at the stand pose is blended in from it over the settle period like
a CPG, so a race treats both kinds of lane alike.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gaitgen.control.shaping import CommandShaper
from gaitgen.control.timeline import EpisodeConfig
from gaitgen.errors import UsageError
from gaitgen.robots import RobotModel
from gaitgen.storage import atomic_write

HEADER = "#WEBOTS_MOTION,V1.0"
UNCHANGED = "*"
_TIME = re.compile(r"^(\d+):([0-5]\d):(\d{3})$")


@dataclass(frozen=True)
class Motion:
    """Keyframes: times (poses,) in s, increasing; poses (poses, joints) in rad, NaN where `*`."""

    joints: tuple[str, ...]
    times: np.ndarray
    poses: np.ndarray
    names: tuple[str, ...]

    @property
    def duration(self) -> float:
        """One loop: the time of the last pose."""
        return float(self.times[-1])

    def filled(self) -> np.ndarray:
        """Poses with every `*` replaced by the joint's previous value (cyclically: a leading `*`
        holds the value the loop's last pose left). Columns that are all `*` stay NaN."""
        valid = ~np.isnan(self.poses)
        rows = np.arange(len(self.times))[:, None]
        last = np.maximum.accumulate(np.where(valid, rows, -1), axis=0)
        wrap = np.where(valid, rows, -1).max(axis=0)  # last defined pose of each column
        source = np.where(last >= 0, last, wrap)
        return np.take_along_axis(self.poses, np.maximum(source, 0), axis=0)

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Joint angles (len(t), joints) at times t, looping, linear between poses."""
        poses = self.filled()
        times = self.times
        if times[0] > 0:  # the loop's wrap-around segment: from the last pose to the first
            times, poses = np.r_[0.0, times], np.vstack([poses[-1], poses])
        phase = np.mod(t, self.duration) if self.duration > 0 else np.zeros_like(t)
        return interpolate(times, poses, phase)


def interpolate(knots: np.ndarray, values: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Piecewise-linear values (len(t), columns) through (knots, values (knots, columns)), clamped."""
    if len(knots) == 1:
        return np.repeat(values[:1], len(t), axis=0)
    i = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, len(knots) - 2)
    span = knots[i + 1] - knots[i]
    u = np.clip((t - knots[i]) / span, 0.0, 1.0)[:, None]
    return values[i] * (1.0 - u) + values[i + 1] * u


# --- the file format ------------------------------------------------------------------------

def parse_motion(text: str, label: str) -> Motion:
    """A motion from the text of a .motion file; every error names the file and the line."""
    lines = [(n, line.strip()) for n, line in enumerate(text.splitlines(), start=1) if line.strip()]
    if not lines:
        raise UsageError(f"motion file {label} is empty")
    number, header = lines[0]
    fields = [f.strip() for f in header.split(",")]
    if ",".join(fields[:2]) != HEADER or len(fields) < 3:
        raise UsageError(f"motion file {label}, line {number}: the header must be {HEADER},<joint names>")
    joints = tuple(fields[2:])
    repeated = sorted({j for j in joints if joints.count(j) > 1})
    if repeated or "" in joints:
        raise UsageError(f"motion file {label}, line {number}: joint {repeated[0] if repeated else '(empty)'!r} "
                         "named twice or empty")
    times, names, poses = [], [], []
    for number, line in lines[1:]:
        cells = [c.strip() for c in line.split(",")]
        where = f"motion file {label}, line {number}"
        if len(cells) != 2 + len(joints):
            raise UsageError(f"{where}: {len(cells) - 2} angles for {len(joints)} joints")
        match = _TIME.match(cells[0])
        if not match:
            raise UsageError(f"{where}: time {cells[0]!r} is not mm:ss:mmm")
        minutes, seconds, millis = (int(g) for g in match.groups())
        time = minutes * 60 + seconds + millis / 1000
        if times and time <= times[-1]:
            raise UsageError(f"{where}: time {cells[0]} is not after the previous pose's")
        pose = [_angle(cell, where) for cell in cells[2:]]
        times.append(time)
        names.append(cells[1])
        poses.append(pose)
    if not poses:
        raise UsageError(f"motion file {label} has no poses (only a header)")
    return Motion(joints, np.array(times), np.array(poses, dtype=float), tuple(names))


def _angle(cell: str, where: str) -> float:
    """A cell's angle in radians; NaN for `*` (unchanged)."""
    if cell == UNCHANGED:
        return np.nan
    try:
        value = float(cell)
    except ValueError:
        raise UsageError(f"{where}: angle {cell!r} is not a number or {UNCHANGED}") from None
    if not np.isfinite(value):
        raise UsageError(f"{where}: angle {cell!r} is not finite")
    return value


def read_motion(path: Path) -> Motion:
    if not path.is_file():
        raise UsageError(f"motion file {path} not found")
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as error:
        raise UsageError(f"motion file {path} cannot be read ({error})") from None
    return parse_motion(text, str(path))


def format_motion(motion: Motion, exact: bool = False) -> str:
    """The file's text: ms time stamps, 5 decimals (10 microradians) or, `exact`, each angle's
    shortest round-trip digits (an export: its play is then the gait's own commands), `*` for NaN."""
    millis = np.round(motion.times * 1000).astype(int)
    if (np.diff(millis) <= 0).any() or millis[0] < 0:
        raise ValueError("pose times must increase by at least 1 ms")
    rows = [",".join((HEADER, *motion.joints))]
    for ms, name, pose in zip(millis, motion.names, motion.poses):
        stamp = f"{ms // 60000:02d}:{ms // 1000 % 60:02d}:{ms % 1000:03d}"
        cells = (UNCHANGED if np.isnan(v) else repr(float(v)) if exact else f"{v:.5f}" for v in pose)
        rows.append(",".join((stamp, name, *cells)))
    return "\n".join(rows) + "\n"


def write_motion(path: Path, motion: Motion) -> None:
    atomic_write(path, format_motion(motion).encode())


# --- motion -> servo commands ---------------------------------------------------------------

def motion_commands(robot: RobotModel, motion: Motion, config: EpisodeConfig, label: str) -> np.ndarray:
    """Servo commands (ticks, nu) of a motion played from the stand pose for settle + episode.

    Joints the robot slaves to another (Nao's RHipYawPitch) are left to their equality
    constraint, as Webots' Nao couples them too; joints the file never sets hold the stand pose.
    A motion that starts at the stand pose (an export: it ramps in itself) is played as it is.
    """
    unknown = [j for j in motion.joints if j not in robot.joint_names and j not in robot.biped.slaved]
    if unknown:
        raise UsageError(f"motion file {label}: joint {unknown[0]!r} is not a joint of {robot.biped.name}")
    filled = motion.filled()
    driven = [k for k, j in enumerate(motion.joints) if j in robot.joint_names and not np.isnan(filled[:, k]).all()]
    joint_ids = robot.joint_ids([motion.joints[k] for k in driven])
    ticks = config.ticks(robot)
    dt = robot.biped.physics.control_period
    driven_motion = Motion(tuple(motion.joints[k] for k in driven), motion.times, motion.poses[:, driven], motion.names)
    targets = driven_motion.sample(np.arange(ticks) * dt)
    shaper = CommandShaper(robot, joint_ids, 1, 0.0 if _from_stand(robot, joint_ids, targets) else config.settle_s)
    return np.stack([shaper(tick, targets[None, tick])[0] for tick in range(ticks)])


def _from_stand(robot: RobotModel, joint_ids: np.ndarray, targets: np.ndarray) -> bool:
    """Whether the motion's first target is the stand pose (to the file's 5 decimals): then it needs
    no blend, and a second one would slow its own ramp (the exported frontal walk then fell)."""
    return bool(len(targets)) and bool(np.allclose(targets[0], robot.stand_ctrl[joint_ids], atol=1e-4, rtol=0))
