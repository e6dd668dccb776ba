"""The walk engine: a command gait as a `Controller` that takes (vx, vy, yaw rate) at any tick.

    engine = result.controller(robot, config)          # a gait with a [command] box
    engine.command((0.2, 0.0, 0.5))                     # m/s, m/s, rad/s; any tick, any row
    joints = engine(tick, readings)                     # as every Controller

What a walk engine on a real robot does with a request (B-Human's, rUNSWift's, ALMotion's): the
wanted command is slewed at most `accel` per second (so every joint command stays continuous
through a change, however abrupt the request), the CPG follows the slewed command at once (no stop,
no restart), and a stop request (0, 0, 0) fades the stepping out to the stand pose over STOP_S;
the next non-zero command fades it back in over START_S while the clock keeps running. An episode
with a schedule in its timeline (`EpisodeConfig.commands`: evolution, validation, replay) takes
its commands from there until the first `command()` call, which takes over from it.
"""

from __future__ import annotations

import bisect

import numpy as np

from gaitgen.control.feedback import GaitFeedback
from gaitgen.control.shaping import CommandShaper
from gaitgen.control.timeline import EpisodeConfig
from gaitgen.cpg.commanded import CommandedCPG
from gaitgen.gaits.command import CommandBox
from gaitgen.robots import RobotModel

START_S = 0.4  # from standing to stepping: a quick fade-in, so a start reaches speed in about a second
STOP_S = 1.0  # the drive's stop (`control.steer.STOP_S`): 1 of 28 stops fell at 1 s, 2 of 7 at 2 s
IDLE = 0.02  # a command within 2 % of the box on every axis is a stop request


class WalkEngine:
    """A population's walk engine (rows = the CPG's population), tick by tick."""

    def __init__(self, robot: RobotModel, joint_ids: np.ndarray, cpg: CommandedCPG, box: CommandBox,
                 config: EpisodeConfig, reflex: GaitFeedback | None = None, keys: tuple[str, ...] = ()) -> None:
        self.robot, self.joint_ids, self.cpg, self.box, self.reflex = robot, joint_ids, cpg, box, reflex
        self.keys = tuple(keys)
        self.rows = cpg.shape[0]
        self.shaper = CommandShaper(robot, joint_ids, self.rows, config.settle_s)
        self._dt = robot.biped.physics.control_period
        self._schedule = config.commands or None  # its starts and commands as a list and an array, for a bisect a tick
        self._starts = [float(segment[0]) for segment in config.commands]
        self._values = np.array([segment[1:] for segment in config.commands], dtype=float).reshape(-1, 3)
        self._accel = np.asarray(box.accel) * self._dt
        self._scale = np.maximum(np.abs(box.low), np.abs(box.high))
        self.wanted = np.zeros((self.rows, 3))  # what was asked for
        self.current = np.zeros((self.rows, 3))  # what the CPG follows: the request, slewed
        self._gate = np.zeros(self.rows)  # 0 standing .. 1 stepping
        self._stopping = False
        self._tick = 0

    def command(self, velocity, rows: np.ndarray | slice = slice(None)) -> None:
        """Ask for (vx, vy, yaw) (m/s, m/s, rad/s) from the next tick: checked against the box (one line
        naming what is wrong) and scaled onto its inscribed ellipsoid if beyond it; from now on the
        engine follows these calls, not its timeline's schedule."""
        self._schedule = None
        self.wanted[rows] = self.box.limit(self.box.check(velocity))

    @property
    def walking(self) -> np.ndarray:
        """Rows whose stepping has not faded out (moveIsActive)."""
        return self._gate > 0

    def __call__(self, tick: int, readings: np.ndarray | None) -> np.ndarray:
        if self._schedule is not None and not self._stopping:
            self.wanted[:] = self._values[max(bisect.bisect_right(self._starts, tick * self._dt) - 1, 0)]
        self.current += np.minimum(np.maximum(self.wanted - self.current, -self._accel), self._accel)  # a clip
        idle = np.all(np.abs(self.wanted) <= IDLE * self._scale, axis=1)
        self._gate = np.minimum(np.maximum(self._gate + np.where(idle, -self._dt / STOP_S, self._dt / START_S), 0.0), 1.0)
        self.cpg.set_command(self.current)
        s, offset = (None, None) if self.reflex is None else self.reflex(readings, self.cpg)
        if tick > 0:
            self.cpg.step(self._dt, s)
        self._tick = tick
        fade = (self._gate * self._gate * (3.0 - 2.0 * self._gate))[:, None]  # smoothstep, vectorised
        return self.shaper(tick, self.cpg.targets(), offset, fade)

    def stop(self) -> float:
        """A soft stop: the request goes to (0, 0, 0), so the stepping fades out over STOP_S."""
        self._stopping = True
        self.wanted[:] = 0.0
        return STOP_S
