"""`gaitgen deploy --schedule`: a drive schedule's whole command stream, checked as a result's is.

The Driver reads no sensor, so the stream a deploy will send is known up front: the schedule's
ticks, then the soft stop at its end (`ScheduleController.stop`). A probe controller runs it all and
`plan.check_stream` (the same refusal as `deploy RESULT`) sees what the CPG asked for before the
shaper's clip and what would be sent; the deploy then gets a fresh source, which, deterministic,
sends exactly the stream that was checked.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from gaitgen.control.blocks import SpeedMap
from gaitgen.drive.run import ScheduleController, schedule_source
from gaitgen.drive.schedule import Segment, drive_commands
from gaitgen.naoqi.deploy import Job
from gaitgen.naoqi.plan import check_stream
from gaitgen.results import Result
from gaitgen.robots import RobotModel


class _Asked:
    """The robot model a CommandShaper clips with, keeping what it was asked for (the clip's input)."""

    def __init__(self, robot: RobotModel) -> None:
        self._robot, self.rows = robot, []

    def __getattr__(self, name: str) -> Any:
        return getattr(self._robot, name)

    def limit_targets(self, targets: np.ndarray, previous: np.ndarray) -> np.ndarray:
        self.rows.append(np.array(targets[0]))
        return self._robot.limit_targets(targets, previous)


def stream(source: ScheduleController) -> tuple[np.ndarray, np.ndarray]:
    """What `source` would send a robot to the end of its soft stop: (wanted, commands), (ticks, nu) each.

    Reaches into the Driver's CommandShaper (`_shaper`): it has no public hook for its unclipped input."""
    asked = _Asked(source.robot)
    source.driver._shaper.robot = asked
    commands = [source(k, None)[0] for k in range(source.ticks)]
    stop_ticks = int(round(source.stop() / source.dt))  # as deploy's loop: stop at the last tick, then its length
    commands += [source(k, None)[0] for k in range(source.ticks, source.ticks + stop_ticks)]
    return np.array(asked.rows), np.array(commands)


def spans(segments: tuple[Segment, ...], dt: float, commands: Mapping[str, Result], ticks: int) -> list[tuple[int, str]]:
    """Who sends from which tick: each segment, named with its result; the soft stop after the last."""
    named = [(int(round(s.at / dt)), f"--schedule command {s.command} at {s.at:g} s"
              + (f" ({commands[s.command].path})" if s.command in commands else "")) for s in segments]
    return named + [(ticks, "--schedule's soft stop at its end")]


def schedule_plan(robot: RobotModel, segments: tuple[Segment, ...], seconds: float, speeds: dict[str, SpeedMap],
                  commands: Mapping[str, Result] | None = None) -> ScheduleController:
    """The schedule's controller for a deploy, once its whole stream has passed `check_stream` (refused: UsageError)."""
    commands = commands or drive_commands()
    probe = schedule_source(robot, segments, seconds, speeds, commands)
    wanted, sent = stream(probe)
    check_stream(robot, wanted, sent, spans(segments, probe.dt, commands, probe.ticks))
    return schedule_source(robot, segments, seconds, speeds, commands)


def schedule_job(controller: ScheduleController) -> Job:
    """A checked schedule as a deploy: the Driver's joints, from the stand pose, distance measured forward."""
    robot = controller.robot
    return Job("drive", robot, controller, list(controller.joints), controller.ticks, robot.stand_ctrl.copy(),
               np.array([1.0, 0.0]))
