"""A result's gait as a Webots `.motion` keyframe file: whole periods of its steady commands."""

from __future__ import annotations

import dataclasses

from dataclasses import dataclass

import numpy as np

from gaitgen.cpg import mean_period, upward_crossings
from gaitgen.errors import UsageError
from gaitgen.playback.motion import Motion, interpolate
from gaitgen.results import Result
from gaitgen.robots import RobotModel

EXPORT_WARMUP_S = 3.0  # after the settle: the limit cycle has converged onto its cycle by then


@dataclass(frozen=True)
class Export:
    """A gait's steady cycle as keyframes, and where in the gait's commands it was cut."""

    motion: Motion
    start_s: float  # the time (from the episode's tick 0) of the motion's first pose
    period_s: float


def gait_motion(robot: RobotModel, result: Result, periods: int, step_s: float) -> Export:
    """Whole periods of the gait's steady servo commands as a looping motion, keyframes ~step_s apart.

    The cut starts at an upward crossing of the most swinging joint after the CPG has settled
    on its cycle, and lasts a whole number of measured periods, so the motion loops without a
    jump. Every joint is written (stand pose for those the gait holds, and the slaved joints
    equal to their leader) so that the Webots Nao takes the whole posture.
    """
    settle = result.settle_s
    guess = 2 * np.pi * result.tau
    episode = dataclasses.replace(result.episode(EXPORT_WARMUP_S + 3 * guess * (periods + 2)), tau_factors=(1.0,))
    commands = result.commands(robot, episode)  # one frequency, the gene's, even for a [sprint] gait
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
