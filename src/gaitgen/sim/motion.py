"""Webots `.motion` keyframe files: read, write, play as a controller, and export a gait as one.

The format (Webots' `Motion` class): a header `#WEBOTS_MOTION,V1.0,<joint names>`, then one
row a pose, `mm:ss:mmm,<pose name>,<angle per joint>` (radians); a cell `*` leaves that joint
where the previous pose put it.

As a controller a motion is played the way Webots plays a looping motion: the pose times are
when the joints reach each pose, the joints move linearly in between (sampled at the 10 ms
control ticks), and after the last pose it starts again (before a first pose later than 0 the
joints move from the last pose towards it). Joints not in the file hold the stand pose, and the
motion is blended in from the stand pose over the settle period like a CPG, so a race treats
both kinds of lane alike.
"""

from __future__ import annotations

import argparse
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gaitgen.cli_support import emit, positive
from gaitgen.errors import UsageError
from gaitgen.robots import RobotModel, load
from gaitgen.sim.episode import CommandShaper, EpisodeConfig

HEADER = "#WEBOTS_MOTION,V1.0"
UNCHANGED = "*"
EXPORT_WARMUP_S = 3.0  # after the settle: the limit cycle has converged onto its cycle by then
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


def format_motion(motion: Motion) -> str:
    """The file's text: ms time stamps, 5 decimals (10 microradians), `*` for NaN."""
    millis = np.round(motion.times * 1000).astype(int)
    if (np.diff(millis) <= 0).any() or millis[0] < 0:
        raise ValueError("pose times must increase by at least 1 ms")
    rows = [",".join((HEADER, *motion.joints))]
    for ms, name, pose in zip(millis, motion.names, motion.poses):
        stamp = f"{ms // 60000:02d}:{ms // 1000 % 60:02d}:{ms % 1000:03d}"
        cells = (UNCHANGED if np.isnan(v) else f"{v:.5f}" for v in pose)
        rows.append(",".join((stamp, name, *cells)))
    return "\n".join(rows) + "\n"


def write_motion(path: Path, motion: Motion) -> None:
    from gaitgen.evolve.files import atomic_write

    atomic_write(path, format_motion(motion).encode())


# --- motion -> servo commands ---------------------------------------------------------------

def motion_commands(robot: RobotModel, motion: Motion, config: EpisodeConfig, label: str) -> np.ndarray:
    """Servo commands (ticks, nu) of a motion played from the stand pose for settle + episode.

    Joints the robot slaves to another (Nao's RHipYawPitch) are left to their equality
    constraint, as Webots' Nao couples them too; joints the file never sets hold the stand pose.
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
    shaper = CommandShaper(robot, joint_ids, 1, config.settle_s)
    return np.stack([shaper(tick, targets[None, tick])[0] for tick in range(ticks)])


def result_commands(robot: RobotModel, result, config: EpisodeConfig) -> np.ndarray:
    """Servo commands (ticks, nu) of a result file's gait: its CPG, shaped as in evaluation."""
    from gaitgen.sim.engine import open_loop_commands

    codec = result.gait.codec(result.oscillator)
    oscillator = result.gait.oscillator(result.oscillator, codec.decode(result.genes[None]))
    return open_loop_commands(robot, robot.joint_ids(result.gait.joints), oscillator, config)[0]


# --- a gait -> a motion -----------------------------------------------------------------------

@dataclass(frozen=True)
class Export:
    """A gait's steady cycle as keyframes, and where in the gait's commands it was cut."""

    motion: Motion
    start_s: float  # the time (from the episode's tick 0) of the motion's first pose
    period_s: float


def gait_motion(robot: RobotModel, result, periods: int, step_s: float) -> Export:
    """Whole periods of the gait's steady servo commands as a looping motion, keyframes ~step_s apart.

    The cut starts at an upward crossing of the most swinging joint after the CPG has settled
    on its cycle, and lasts a whole number of measured periods, so the motion loops without a
    jump. Every joint is written (stand pose for those the gait holds, and the slaved joints
    equal to their leader) so that the Webots Nao takes the whole posture.
    """
    from gaitgen.cpg import mean_period, upward_crossings

    settle = float(result.data.get("settle_s", EpisodeConfig.settle_s))
    guess = 2 * np.pi * float(result.data["parameters"]["tau"])
    config = EpisodeConfig(episode_s=EXPORT_WARMUP_S + 3 * guess * (periods + 2), settle_s=settle)
    commands = result_commands(robot, result, config)
    dt = robot.biped.physics.control_period
    first = round((settle + EXPORT_WARMUP_S) / dt)
    steady = commands[first:, robot.joint_ids(result.gait.joints)]
    lead = int(np.argmax(np.ptp(steady, axis=0)))
    try:
        period = mean_period(steady[:, lead], dt)
    except ValueError:
        raise UsageError(f"result file {result.path}: the gait does not oscillate, so it has no cycle to export") from None
    start = first * dt + float(upward_crossings(steady[:, lead], dt)[0])
    count = max(2, round(periods * period / step_s))
    rel = np.round(np.arange(count + 1) * periods * period / count, 3)
    angles = interpolate(np.arange(len(commands)) * dt, commands, start + rel)
    names = [j.name for j in robot.biped.hinges]
    column = {name: i for i, name in enumerate(robot.joint_names)}
    index = [column[robot.biped.slaved.get(name, name)] for name in names]
    motion = Motion(tuple(names), rel, angles[:, index], tuple(f"Pose{k + 1}" for k in range(count + 1)))
    return Export(motion, start, period)


# --- command line -----------------------------------------------------------------------------

def cmd_export(args: argparse.Namespace) -> None:
    from gaitgen.storage import writable
    from gaitgen.sim.replay import load_result

    path = writable(Path(args.motion))
    if path.suffix != ".motion":
        raise UsageError(f"--motion must end in .motion (Webots reads that), got {args.motion}")
    result = load_result(Path(args.result))
    export = gait_motion(load(), result, args.periods, args.step_ms / 1000)
    write_motion(path, export.motion)
    summary: dict[str, Any] = {
        "motion": str(path), "gait": result.gait.name, "joints": len(export.motion.joints),
        "poses": len(export.motion.times), "period_s": export.period_s, "periods": args.periods,
        "duration_s": export.motion.duration, "cut_at_s": export.start_s,
    }

    def human(s: dict[str, Any]) -> None:
        print(f"wrote {s['motion']}: {s['periods']} periods of {s['gait']} ({s['period_s']:.3f} s each), "
              f"{s['poses']} poses of {s['joints']} joints over {s['duration_s']:.3f} s (loops)")

    emit(summary, args.json, human)


def add_command(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("export", help="write a result's gait as a Webots .motion keyframe file")
    parser.add_argument("result", metavar="RESULT.json")
    parser.add_argument("--motion", required=True, metavar="PATH.motion", help="the .motion file to write")
    parser.add_argument("--periods", type=positive(int, "--periods"), default=4,
                        help="whole gait periods in the (looping) motion (default 4)")
    parser.add_argument("--step-ms", type=positive(float, "--step-ms"), default=40.0,
                        help="keyframe spacing in ms (default 40, rounded to fit the periods)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(func=cmd_export)
