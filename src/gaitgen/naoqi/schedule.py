"""`gaitgen deploy --schedule`: a drive schedule's whole command stream, checked as a result's is.

Without readings the Driver's stream is known up front (a closed-loop command's reflexes add to it
live, as a closed-loop result's do to its plan): the schedule's ticks, then the soft stop at its
end (`ScheduleController.stop`). A probe controller runs it all and
`plan.check_stream` (the same refusal as `deploy RESULT`) sees what the CPG asked for before the
shaper's clip and what would be sent; the deploy then gets a fresh source, which, deterministic,
sends exactly the stream that was checked.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from gaitgen.control.blocks import SpeedMap
from gaitgen.drive.run import ScheduleController, schedule_source
from gaitgen.drive.schedule import Segment, drive_commands
from gaitgen.naoqi.deploy import Job
from gaitgen.naoqi.plan import check_stream
from gaitgen.results import Result
from gaitgen.robots import RobotModel


def stream(source: ScheduleController) -> tuple[np.ndarray, np.ndarray]:
    """What `source` would send a robot to the end of its soft stop: (wanted, commands), (ticks, nu)
    each; wanted is what the Driver's shaper was asked for before its clip."""
    wanted, commands = [], []

    def tick(k: int) -> None:
        commands.append(source(k, None)[0])
        wanted.append(source.driver.shaper.wanted[0].copy())

    for k in range(source.ticks):
        tick(k)
    stop_ticks = int(round(source.stop() / source.dt))  # as deploy's loop: stop at the last tick, then its length
    for k in range(source.ticks, source.ticks + stop_ticks):
        tick(k)
    return np.array(wanted), np.array(commands)


def spans(segments: tuple[Segment, ...], dt: float, commands: Mapping[str, Result], ticks: int) -> list[tuple[int, str]]:
    """Who sends from which tick: each segment, named with its result; the soft stop after the last."""
    named = [(int(round(s.at / dt)), f"--schedule command {s.command} at {s.at:g} s"
              + (f" ({commands[s.command].path})" if s.command in commands else "")) for s in segments]
    return named + [(ticks, "--schedule's soft stop at its end")]


def schedule_plan(robot: RobotModel, segments: tuple[Segment, ...], seconds: float, speeds: dict[str, SpeedMap],
                  commands: Mapping[str, Result] | None = None) -> ScheduleController:
    """The schedule's controller for a deploy, once its whole stream has passed `check_stream` (refused: UsageError)."""
    commands = commands or drive_commands(robot.biped.name)
    probe = schedule_source(robot, segments, seconds, speeds, commands)
    wanted, sent = stream(probe)
    check_stream(robot, wanted, sent, spans(segments, probe.dt, commands, probe.ticks))
    return schedule_source(robot, segments, seconds, speeds, commands)


def schedule_job(controller: ScheduleController) -> Job:
    """A checked schedule as a deploy: the Driver's joints, from the stand pose, distance measured forward."""
    robot = controller.robot
    return Job("drive", robot, controller, list(controller.joints), controller.ticks, robot.stand_ctrl.copy(),
               np.array([1.0, 0.0]))
