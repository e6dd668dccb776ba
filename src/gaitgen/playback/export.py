"""A result's gait as a Webots `.motion` keyframe file, checked by a simulated play before it is written.

The motion is the gait's own servo commands from tick 0, as every other path sends them: the
stand pose, the settle blend into the CPG, then `seconds` of walking (on the gait's [sprint] tau
schedule, if it has one). A cut of the steady cycle alone would start mid-stride, and the robot,
standing, falls from that jump; so the file starts at the stand pose and is meant to be played
once (looped, it restarts from the stand pose). Keyframes default to one a control tick and the
angles keep every digit, so the check plays exactly the gait's commands: the shipped frontal walk
is that sensitive (its 30 s without a fall were selected on these numbers): with 20 or 40 ms
keyframes, linear in between, or its angles rounded to 5 decimals, it fell within 7 s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitgen.errors import UsageError
from gaitgen.playback.motion import Motion, format_motion, interpolate, parse_motion
from gaitgen.playback.race import motion_lane, race
from gaitgen.results import Result
from gaitgen.robots import RobotModel
from gaitgen.sim.task import Metrics


@dataclass(frozen=True)
class Export:
    """A gait's keyframes, the file's text that was checked, the tau schedule, the check's figures."""

    motion: Motion
    text: str
    seconds: float  # walking after the settle
    tau_factors: tuple[float, ...]  # the [sprint] schedule, () for a constant tau
    check: Metrics  # the simulated play of the file's text


def gait_motion(robot: RobotModel, result: Result, seconds: float, step_s: float) -> Motion:
    """The gait's servo commands over its settle + `seconds` as keyframes ~step_s apart (every joint).

    Every hinge is written (stand pose for those the gait holds, the slaved joints equal to their
    leader) so that the Webots Nao takes the whole posture; the first pose is the stand pose, the
    last holds the last tick's command (a play of settle + `seconds` never wraps to the first).
    """
    config = result.episode(seconds)
    commands = result.commands(robot, config)  # the settle blend and the [sprint] schedule included
    dt = robot.biped.physics.control_period
    end = len(commands) * dt
    count = max(1, round(end / max(step_s, dt)))
    times = np.round(np.linspace(0.0, end, count + 1), 3)
    angles = interpolate(np.arange(len(commands)) * dt, commands, times)
    names = [j.name for j in robot.biped.hinges]
    column = {name: i for i, name in enumerate(robot.joint_names)}
    index = [column[robot.biped.slaved.get(name, name)] for name in names]
    return Motion(tuple(names), times, angles[:, index], tuple(f"Pose{k + 1}" for k in range(count + 1)))


def play_check(robot: RobotModel, text: str, seconds: float) -> Metrics:
    """A motion file's text played as `gaitgen race` plays a .motion file, over settle + `seconds`.

    The text, not the arrays: what the file says is what a player gets.
    """
    played = parse_motion(text, "export")
    return race(robot, [motion_lane(robot, played, seconds, "export")], seconds).metrics[0]


def checked_export(robot: RobotModel, result: Result, seconds: float, step_s: float) -> Export:
    """`gait_motion`, refused (one line) if its simulated play falls: a file that falls is not a walk."""
    motion = gait_motion(robot, result, seconds, step_s)
    text = format_motion(motion, exact=True)
    check = play_check(robot, text, seconds)
    if check.fell[0]:
        raise UsageError(f"result file {result.path}: its motion ({step_s * 1000:g} ms keyframes) fell at "
                         f"{check.fall_time_s[0]:.2f} s of a {seconds:g} s simulated play; not written "
                         "(try --step-ms 10 or fewer --seconds)")
    return Export(motion, text, seconds, result.episode(seconds).tau_factors, check)
