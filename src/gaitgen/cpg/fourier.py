"""The open-loop baselines: a partial Fourier series (Shafii et al.) and the sinusoid (one harmonic).

    target_i = C_i + ramp(t) * sum_{k=1..N} A_ik sin(k * phase + phi_ik),   d(phase)/dt = 1 / tau

The running phase replaces the design's t / tau: equal while tau is constant, but a change of
tau mid-run then bends the output instead of jumping it (t / tau would jump by t * d(1/tau)).
So the sinusoid is as continuous as the limit-cycle oscillator under a speed change; what it
lacks is coupling, i.e. it cannot pull itself back after a disturbance. ramp(t) is a smoothstep
from 0 to 1 over the first ramp_s seconds, so the swing starts from the offset without a jump.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from gaitgen.cpg.base import (
    PARAM_RATE,
    Smoothed,
    as_array,
    check_dt,
    check_non_negative,
    check_positive,
    smoothstep,
)


class Fourier:
    """N-harmonic oscillators without coupling: amplitude and phase are (population, oscillators, N).

    phase is phi_ik, the phase of each harmonic at time 0. Changes of amplitude and offset while
    running follow a critically damped path (`gaitgen.cpg.base.Smoothed`), tau acts at once.
    """

    def __init__(
        self,
        tau: ArrayLike,
        amplitude: ArrayLike,
        offset: ArrayLike = 0.0,
        *,
        phase: ArrayLike = 0.0,
        ramp_s: float = 1.0,
        param_rate: float = PARAM_RATE,
    ) -> None:
        amplitude = np.asarray(amplitude, dtype=float)
        if amplitude.ndim != 3:
            raise ValueError(f"amplitude must have shape (population, oscillators, harmonics), got {amplitude.shape}")
        self._harmonic_shape: tuple[int, int, int] = amplitude.shape  # type: ignore[assignment]
        population, n, harmonics = self._harmonic_shape
        self._shape = (population, n)
        if not ramp_s >= 0:
            raise ValueError(f"ramp_s must be >= 0, got {ramp_s}")
        self._ramp_s = ramp_s
        self._harmonics = np.arange(1, harmonics + 1, dtype=float)
        self._tau = self._checked_tau(tau)
        self._amplitude = Smoothed(self._checked_amplitude(amplitude), param_rate)
        self._offset = Smoothed(as_array("offset", offset, self._shape), param_rate)
        self._phase = as_array("phase", phase, self._harmonic_shape)
        self.reset()

    @property
    def shape(self) -> tuple[int, int]:
        return self._shape

    @property
    def tau(self) -> np.ndarray:
        return self._tau.copy()

    def reset(self, phase: ArrayLike | None = None) -> None:
        """Restart at time 0 (ramp included) with phase phi (default: the one given at construction)."""
        if phase is not None:
            self._phase = as_array("phase", phase, self._harmonic_shape)
        self._amplitude.settle()
        self._offset.settle()
        self._running_phase = np.zeros(self._shape[0])
        self._time = 0.0

    def phases(self) -> np.ndarray:
        """Phase of the first harmonic, sin-convention, wrapped to (-pi, pi]."""
        angle = self._running_phase[:, None] + self._phase[:, :, 0]
        return np.angle(np.exp(1j * angle))

    def offsets(self) -> np.ndarray:
        return self._offset.value.copy()

    def targets(self) -> np.ndarray:
        angle = self._running_phase[:, None, None] * self._harmonics + self._phase
        swing = (self._amplitude.value * np.sin(angle)).sum(axis=2)
        ramp = 1.0 if self._ramp_s == 0 else smoothstep(self._time / self._ramp_s)
        return self._offset.value + ramp * swing

    def set_params(
        self,
        *,
        tau: ArrayLike | None = None,
        amplitude: ArrayLike | None = None,
        offset: ArrayLike | None = None,
    ) -> None:
        if tau is not None:
            self._tau = self._checked_tau(tau)
        if amplitude is not None:
            self._amplitude.set(self._checked_amplitude(amplitude))
        if offset is not None:
            self._offset.set(as_array("offset", offset, self._shape))

    def step(self, dt: float, feedback: np.ndarray | None = None) -> None:
        check_dt(dt)
        if feedback is not None:
            raise ValueError("feedback: the sine and Fourier oscillators have no input")
        self._running_phase = self._running_phase + dt / self._tau
        self._time += dt
        self._amplitude.step(dt)
        self._offset.step(dt)

    def _checked_tau(self, tau: ArrayLike) -> np.ndarray:
        return check_positive("tau", as_array("tau", tau, (self._shape[0],)))

    def _checked_amplitude(self, amplitude: ArrayLike) -> np.ndarray:
        return check_non_negative("amplitude", as_array("amplitude", amplitude, self._harmonic_shape))


class Sine(Fourier):
    """The thesis' sinusoidal baseline: target = c + ramp(t) * A sin(phase + phi), A and phi (population, n)."""

    def __init__(
        self,
        tau: ArrayLike,
        amplitude: ArrayLike,
        offset: ArrayLike = 0.0,
        *,
        phase: ArrayLike = 0.0,
        ramp_s: float = 1.0,
        param_rate: float = PARAM_RATE,
    ) -> None:
        amplitude = np.asarray(amplitude, dtype=float)
        if amplitude.ndim != 2:
            raise ValueError(f"amplitude must have shape (population, oscillators), got {amplitude.shape}")
        super().__init__(
            tau, amplitude[..., None], offset, phase=_one_harmonic(phase), ramp_s=ramp_s, param_rate=param_rate
        )

    def reset(self, phase: ArrayLike | None = None) -> None:
        super().reset(None if phase is None else _one_harmonic(phase))

    def set_params(
        self,
        *,
        tau: ArrayLike | None = None,
        amplitude: ArrayLike | None = None,
        offset: ArrayLike | None = None,
    ) -> None:
        super().set_params(tau=tau, amplitude=None if amplitude is None else _one_harmonic(amplitude), offset=offset)


def _one_harmonic(value: ArrayLike) -> np.ndarray:
    return np.asarray(value, dtype=float)[..., None]
