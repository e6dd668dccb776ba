"""What every oscillator model shares: the interface, parameter checks and smooth parameter changes."""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike

PARAM_RATE = 10.0
"""Rate (1/s) of the critically damped path a changed level parameter follows: 99% there after 0.66 s."""


class Oscillator(Protocol):
    """A population of oscillator sets, state arrays shaped (population, oscillators).

    Phase convention (all models): the output swings as ``offset + amplitude * sin(phase)``;
    the phase grows by ``dt / tau`` per step, so 0 is the upward pass through the offset and
    pi/2 the top of the swing.
    """

    @property
    def shape(self) -> tuple[int, int]:
        """(population, oscillators)."""
        ...

    @property
    def tau(self) -> np.ndarray:
        """Each candidate's current tau, (population,) (a copy)."""
        ...

    def reset(self, phase: ArrayLike | None = None) -> None:
        """Back to time 0 with the current parameters (a pending parameter change is completed),
        each oscillator at phase (default: the phase given at construction)."""
        ...

    def phases(self) -> np.ndarray:
        """Current phases (population, oscillators) in (-pi, pi]."""
        ...

    def step(self, dt: float, feedback: np.ndarray | None = None) -> None:
        """Advance by dt seconds; feedback (population, oscillators) is held over the step."""
        ...

    def targets(self) -> np.ndarray:
        """Joint targets now, (population, oscillators), not clipped to the joint ranges."""
        ...

    def offsets(self) -> np.ndarray:
        """The posture the output swings about now, (population, oscillators): a soft stop takes it
        back to the stand pose on its own schedule, faster than the swing."""
        ...

    def set_params(self, *, tau: ArrayLike | None = None, offset: ArrayLike | None = None) -> None:
        """Change parameters while running without a jump in the output.

        Each model adds a keyword for its amplitude (``energy`` or ``amplitude``).
        """
        ...


def trajectory(osc: Oscillator, n_steps: int, dt: float) -> np.ndarray:
    """Open-loop targets of a whole episode, (population, n_steps, oscillators).

    ``out[:, k]`` is ``osc.targets()`` at ``k * dt`` from the current state, i.e. the target held
    during control step k, the same numbers a closed loop ``u = osc.targets(); ...;
    osc.step(dt)`` produces. Advances ``osc`` by n_steps.
    """
    if n_steps < 0:
        raise ValueError(f"n_steps must be >= 0, got {n_steps}")
    population, oscillators = osc.shape
    out = np.empty((population, n_steps, oscillators))
    for k in range(n_steps):
        out[:, k] = osc.targets()
        osc.step(dt)
    return out


def as_array(name: str, value: ArrayLike, shape: tuple[int, ...]) -> np.ndarray:
    """A finite float copy of value broadcast to shape; the error names the parameter."""
    try:
        array = np.broadcast_to(np.asarray(value, dtype=float), shape).copy()
    except ValueError:
        raise ValueError(f"{name} must have shape {shape} (or broadcast to it), got {np.shape(value)}") from None
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be finite")
    return array


def check_positive(name: str, array: np.ndarray) -> np.ndarray:
    bad = np.argwhere(~(array > 0))
    if bad.size:
        index = tuple(int(i) for i in bad[0])
        raise ValueError(f"{name} must be > 0, got {array[index]:g} at index {index}")
    return array


def check_non_negative(name: str, array: np.ndarray) -> np.ndarray:
    bad = np.argwhere(array < 0)
    if bad.size:
        index = tuple(int(i) for i in bad[0])
        raise ValueError(f"{name} must be >= 0, got {array[index]:g} at index {index}")
    return array


def check_dt(dt: float) -> None:
    if not dt > 0:
        raise ValueError(f"dt must be > 0, got {dt}")


def smoothstep(u):
    """0 -> 1 with zero slope at both ends, so a ramp neither starts nor ends with a kink (a number or
    each element of an array; a number stays a Python float: the shaper's blend calls it every tick,
    where np.clip costs 4 us against 0.4)."""
    u = np.clip(u, 0.0, 1.0) if isinstance(u, np.ndarray) else min(max(u, 0.0), 1.0)
    return u * u * (3.0 - 2.0 * u)


class Smoothed:
    """A level parameter (offset, energy, amplitude) that follows its set value along a
    critically damped path: a change bends the output instead of jumping it, and never overshoots
    when started from rest. The update is the exact solution over each step, so any dt is stable.
    """

    _SETTLED = 1e-12

    def __init__(self, value: np.ndarray, rate: float = PARAM_RATE) -> None:
        self.value = value.copy()
        self.target = value.copy()
        self.speed = np.zeros_like(value)
        self.rate = rate
        self.moving = False

    def set(self, target: np.ndarray) -> None:
        self.target = target.copy()
        self.moving = True

    def settle(self) -> None:
        self.value = self.target.copy()
        self.speed[...] = 0.0
        self.moving = False

    def step(self, dt: float) -> None:
        if not self.moving:
            return
        error = self.value - self.target
        drift = (self.speed + self.rate * error) * dt
        decay = np.exp(-self.rate * dt)
        self.value = self.target + (error + drift) * decay
        self.speed = (self.speed - self.rate * drift) * decay
        if np.all(np.abs(self.value - self.target) < self._SETTLED) and np.all(np.abs(self.speed) < self._SETTLED):
            self.settle()
