"""The one controller interface: time and sensor readings in, joint commands out.

Every path that moves a robot drives a `Controller`: the batched simulation (open and closed
loop, in every world), replay, robustness, drive, the second physics engine (PyBullet), a deploy
to a Nao over NAOqi, and the coming Gymnasium environment. What differs between them is only where
the readings come from and where the commands go, as B-Human's walking engine REQUIRES sensor
representations and PROVIDES joint requests every 10 ms, whatever robot provider runs beneath it.

    controller = result.controller(robot, config)     # or gait_controller(...), Driver(...)
    readings = ...                                    # (rows, len(controller.keys)), in that order
    command = controller(tick, readings)              # (rows, nu): every motor of the robot
    seconds = controller.stop()                       # a soft stop; then keep calling it that long

`keys` names the readings (ALMemory's names, `sensing.keys`); an open-loop controller needs none
(`keys == ()`), takes `readings=None`, and so its commands can be made ahead of the physics.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np


class Controller(Protocol):
    rows: int  # robots driven at once (a population, a batch of worlds, one robot)
    keys: tuple[str, ...]  # the readings each tick needs, in order; () for open loop

    def __call__(self, tick: int, readings: np.ndarray | None) -> np.ndarray:
        """Tick `tick`'s servo commands (rows, nu) from that tick's readings (rows, len(keys)).
        Ticks come in order from 0, one call each."""
        ...

    def stop(self) -> float:
        """Begin a soft stop (the motion fades to the stand pose, continuously); its length in s."""
        ...


class Recorded:
    """A controller whose every tick's commands are kept (`sent`: one (rows, nu) array a tick), so
    what a closed loop sent, which depends on its readings, can be tabulated after the run."""

    def __init__(self, controller: Controller) -> None:
        self.controller, self.rows, self.keys = controller, controller.rows, controller.keys
        self.sent: list[np.ndarray] = []

    def __call__(self, tick: int, readings: np.ndarray | None) -> np.ndarray:
        command = self.controller(tick, readings)
        self.sent.append(np.array(command, dtype=float))
        return command

    def stop(self) -> float:
        return self.controller.stop()


class CommandTable:
    """Servo commands fixed ahead, (ticks, nu), as a one-row open-loop `Controller` (a keyframe
    motion, a recorded run): tick k sends row k, the last row after the end."""

    rows, keys = 1, ()

    def __init__(self, commands: np.ndarray) -> None:
        self.commands = np.asarray(commands, dtype=float)

    def __call__(self, tick: int, readings: np.ndarray | None = None) -> np.ndarray:
        return self.commands[min(tick, len(self.commands) - 1)][None]

    def stop(self) -> float:
        return 0.0
