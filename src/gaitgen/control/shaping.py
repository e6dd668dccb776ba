"""How CPG output becomes servo commands, tick by tick: every controller sends the numbers
`CommandShaper` makes, from a CPG whose tau follows the episode's schedule (`scheduled`,
`EpisodeConfig.tau_factors`)."""

from __future__ import annotations

import numpy as np

from gaitgen.control.timeline import EpisodeConfig, blend_weight
from gaitgen.cpg import trajectory
from gaitgen.cpg.base import Oscillator
from gaitgen.robots import RobotModel


class TauScheduled:
    """A CPG whose tau follows a schedule: before the step after tick t its tau is set to its own
    tau times `factors[t]` (the last factor after the end), with `set_params(tau=...)` on the
    running oscillator, so its output bends but never jumps or restarts. Everything else is the
    wrapped oscillator's (`state()`, `set_params(energy=...)`, ...)."""

    def __init__(self, cpg: Oscillator, factors: np.ndarray) -> None:
        self.cpg, self.factors = cpg, factors
        self.own_tau = cpg.tau  # the tau the factors multiply
        self.tick, self._factor = 0, 1.0

    def __getattr__(self, name: str):
        if name == "cpg":  # not set yet (a copy being built): no recursion
            raise AttributeError(name)
        return getattr(self.cpg, name)

    @property
    def shape(self) -> tuple[int, int]:
        return self.cpg.shape

    @property
    def tau(self) -> np.ndarray:
        return self.cpg.tau

    def targets(self) -> np.ndarray:
        return self.cpg.targets()

    def phases(self) -> np.ndarray:
        return self.cpg.phases()

    def step(self, dt: float, feedback: np.ndarray | None = None) -> None:
        factor = float(self.factors[min(self.tick, len(self.factors) - 1)])
        if factor != self._factor:
            self.cpg.set_params(tau=self.own_tau * factor)
            self._factor = factor
        self.cpg.step(dt, feedback)
        self.tick += 1

    def reset(self, phase=None) -> None:
        self.cpg.set_params(tau=self.own_tau)
        self.cpg.reset(phase)
        self.tick, self._factor = 0, 1.0

    def set_params(self, *, tau=None, **levels) -> None:
        if tau is not None:  # a new own tau: the schedule's factors apply to it from the next step
            self.own_tau = np.broadcast_to(np.asarray(tau, dtype=float), self.own_tau.shape).copy()
            self.cpg.set_params(tau=self.own_tau * self._factor)
        if levels:
            self.cpg.set_params(**levels)


def scheduled(cpg: Oscillator, config: EpisodeConfig, robot: RobotModel) -> Oscillator:
    """The CPG of an episode: `cpg` itself, or with its tau on the episode's schedule."""
    factors = config.tau_factor_ticks(robot)
    if factors is None or isinstance(cpg, TauScheduled):
        return cpg
    return TauScheduled(cpg, factors)


def cpg_targets(cpg: Oscillator, config: EpisodeConfig, robot: RobotModel) -> np.ndarray:
    """The CPG's own targets (population, ticks, oscillators) over the episode, on its schedule, not clipped."""
    return trajectory(scheduled(cpg, config, robot), config.ticks(robot), robot.biped.physics.control_period)


class CommandShaper:
    """CPG targets (population, oscillators) -> servo commands (population, nu), one tick at a time.

    Joints outside the gait hold the stand pose; during settle the CPG is blended in; every
    command is clipped to the joint range and slewed at most max_speed per tick.
    """

    def __init__(self, robot: RobotModel, joint_ids: np.ndarray, population: int, settle_s: float) -> None:
        self.robot = robot
        self.joint_ids = joint_ids
        self.settle_s = settle_s
        self.stand = robot.stand_ctrl
        self.previous = np.tile(self.stand, (population, 1))
        self.wanted = self.previous.copy()
        self._stand_rows = self.previous.copy()  # copied each tick: np.tile costs more than the copy
        self._stand_gait = self.stand[joint_ids]  # the gait joints' stand pose

    def __call__(self, tick: int, cpg: np.ndarray, offset: np.ndarray | None = None,
                 fade: float = 1.0) -> np.ndarray:
        """`offset` (population, nu): reflex corrections, blended in with the CPG; `fade` (1 -> 0, a soft
        stop) takes the whole command, swing and posture, back to the stand pose."""
        weight = fade * blend_weight(tick * self.robot.biped.physics.control_period, self.settle_s)
        wanted = self._stand_rows.copy()
        stand = self._stand_gait
        wanted[:, self.joint_ids] = stand + weight * (cpg - stand)
        if offset is not None:
            wanted = wanted + weight * offset
        self.wanted = wanted  # what was asked for, before the clip and slew (a deploy refuses a clip)
        self.previous = self.robot.limit_targets(wanted, self.previous)
        return self.previous
