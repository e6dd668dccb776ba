"""What the driver is made of: each command's CPG read back from its result (`Block`), a parameter
set over the union of their joints (`Params`), and a command's speed map (`SpeedMap`).

A closed-loop command's block also carries its reflexes (`control.feedback.GaitFeedback`) and the
readings they take: the driver runs them with the command's gate, so they fade in and out with it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitgen.control.feedback import GaitFeedback
from gaitgen.cpg import LimitCycle
from gaitgen.cpg.base import Oscillator
from gaitgen.errors import UsageError
from gaitgen.options import inward


@dataclass(frozen=True)
class Params:
    """One parameter set over the union's oscillators, (n,) vectors and (n, n) matrices."""

    tau: float
    amplitude: np.ndarray
    offset: np.ndarray
    a: np.ndarray
    b: np.ndarray
    gate: np.ndarray

    def toward(self, other: Params, s: float, gate: np.ndarray) -> Params:
        """Part of the way to `other`: s of it, each joint's gate gate[j] of it."""
        mixed = [mine + s * (theirs - mine) for mine, theirs in zip(self._fields(), other._fields())]
        mixed[-1] = self.gate + gate * (other.gate - self.gate)
        return Params(*mixed)

    def _fields(self) -> tuple:
        return self.tau, self.amplitude, self.offset, self.a, self.b, self.gate


@dataclass(frozen=True)
class Block:
    """One result's CPG in its own index space (its gait's oscillator order)."""

    joints: tuple[str, ...]
    tau: float
    amplitude: np.ndarray
    offset: np.ndarray
    phase: np.ndarray
    a: np.ndarray
    b: np.ndarray
    alpha: float
    settle_s: float  # how its episodes faded the CPG in from the stand pose: a start from a standstill does the same
    feedback: GaitFeedback | None = None  # a closed-loop command's reflexes
    keys: tuple[str, ...] = ()  # the readings they take

    @classmethod
    def of(cls, name: str, joints: tuple[str, ...], cpg: Oscillator, settle_s: float,
           feedback: GaitFeedback | None = None, keys: tuple[str, ...] = ()) -> Block:
        """A gait's CPG (population 1, what `Genome.build` made of its genes) read back from the
        oscillator: the one place that turns genes into a network stays `gaits/genes.py`."""
        if not isinstance(cpg, LimitCycle):
            raise UsageError(f"result {name}: a drive command needs a limit-cycle gait, not {type(cpg).__name__}")
        x, v = cpg.state()  # on the cycle after construction: x^2 + v^2 = E
        a, b, alpha = cpg.weights()
        return cls(tuple(joints), float(np.ravel(cpg.tau)[0]), np.sqrt(x[0] ** 2 + v[0] ** 2), cpg.targets()[0] - x[0],
                   cpg.phases()[0], a[0], b[0], float(alpha[0]), settle_s, feedback, tuple(keys))


@dataclass(frozen=True)
class SpeedMap:
    """A command's steady speed (m/s along its gait's direction, rad/s for a turn) against the scale of one knob,
    the monotone part only, `speeds` increasing; the range it covers is the shipped range."""

    command: str
    knob: str  # one of KNOBS
    scales: np.ndarray
    speeds: np.ndarray
    unit: str = "m/s"  # rad/s for a turning gait: its yaw rate the way it turns

    @property
    def range(self) -> tuple[float, float]:
        return float(self.speeds[0]), float(self.speeds[-1])

    def scale(self, speed: float) -> float:
        low, high = self.range
        if not np.isfinite([low, high]).all():
            raise UsageError(f"{self.command}@{speed:g}: {self.command} has no shipped speed range (it fell at "
                             "every scale in the speed map)")
        if not low - 1e-9 <= speed <= high + 1e-9:
            shown = inward(low, high)
            raise UsageError(f"{self.command}@{speed:g}: speed outside the shipped range of {self.command}, "
                             f"{shown[0]} to {shown[1]} {self.unit}")
        return float(np.interp(speed, self.speeds, self.scales))
