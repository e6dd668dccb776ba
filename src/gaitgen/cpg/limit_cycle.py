"""The limit-cycle oscillator (Ijspeert/Bourquin) with Mojon's amplitude-normalised coupling.

For oscillator i of one candidate (docs/design.md, "Oscillators")::

    tau dx_i/dt = v_i
    tau dv_i/dt = -alpha ((x_i^2 + v_i^2 - E_i) / E_i) v_i - x_i
                  + sum_j (a_ij x_j + b_ij v_j) sqrt(E_i / E_j) + s_i
    target_i    = c_i + x_i

The cycle is the circle x^2 + v^2 = E exactly (on it the damping term vanishes and what is left
is a harmonic oscillator), so the amplitude is sqrt(E) and the period 2 pi tau. Phase: x =
sqrt(E) sin(phase), v = sqrt(E) cos(phase), i.e. phase = atan2(x, v).

Integration is classic RK4 at the control period. The damping term is cubic: its stiffness is
about (alpha / tau) (3 r^2 / E - 1) for a state at radius r, 2 alpha / tau on the cycle (alpha 1,
tau 0.05 s, dt 0.01 s: 0.4 per step) but enough to blow RK4 up for a state far outside it (a push,
feedback, a big coupling transient). So a candidate whose stiffness times dt exceeds
STABLE_STEP is advanced in m equal RK4 substeps instead; m depends on that candidate's own state
only, so the numbers never depend on the rest of the population. Normally m = 1.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from gaitgen.cpg.base import PARAM_RATE, Smoothed, as_array, check_dt, check_positive


class LimitCycle:
    """A population of coupled limit-cycle oscillator networks, state (population, oscillators).

    tau (population,) and alpha (scalar or (population,)) are shared by one candidate's network;
    energy, offset and phase are (population, oscillators); a and b (population, n, n) with
    a[p, i, j] the weight of j into i (see `gaitgen.cpg.network` to build them). phase is where
    each oscillator starts on its cycle.

    Energies below MIN_ENERGY are raised to it: with E -> 0 the damping term (x^2+v^2)/E grows
    without bound (the feasibility probe's RK4 overflowed; here it would cost ever more substeps),
    and an amplitude of 0.01 rad is a still joint for the robot anyway.
    Changes of energy and offset while running follow a critically damped path
    (`gaitgen.cpg.base.Smoothed`); a change of tau takes effect at once, which only bends the
    output because x and v are continuous.
    """

    MIN_ENERGY = 1e-4
    STABLE_STEP = 1.0  # RK4 is stable to 2.79 on the negative real axis; 1 keeps it accurate too
    MAX_SUBSTEPS = 64  # past this a candidate's state is hopeless: let it overflow and fail, not stall

    def __init__(
        self,
        tau: ArrayLike,
        energy: ArrayLike,
        offset: ArrayLike = 0.0,
        *,
        a: ArrayLike | None = None,
        b: ArrayLike | None = None,
        alpha: ArrayLike = 1.0,
        phase: ArrayLike = 0.0,
        param_rate: float = PARAM_RATE,
    ) -> None:
        energy = np.asarray(energy, dtype=float)
        if energy.ndim != 2:
            raise ValueError(f"energy must have shape (population, oscillators), got {energy.shape}")
        self._shape: tuple[int, int] = energy.shape  # type: ignore[assignment]
        population, n = self._shape
        self._tau = self._checked_tau(tau)
        self._alpha = check_positive("alpha", as_array("alpha", alpha, (population,)))
        self._energy = Smoothed(self._checked_energy(energy), param_rate)
        self._offset = Smoothed(as_array("offset", offset, self._shape), param_rate)
        self._a = as_array("a", 0.0 if a is None else a, (population, n, n))
        self._b = as_array("b", 0.0 if b is None else b, (population, n, n))
        self._phase = as_array("phase", phase, self._shape)
        self.reset()

    @property
    def shape(self) -> tuple[int, int]:
        return self._shape

    @property
    def tau(self) -> np.ndarray:
        return self._tau.copy()

    def weights(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Copies of the coupling weights a, b (population, n, n) and alpha (population,)."""
        return self._a.copy(), self._b.copy(), self._alpha.copy()

    def reset(self, phase: ArrayLike | None = None) -> None:
        """Restart on the limit cycle at phase (default: the phase given at construction)."""
        if phase is not None:
            self._phase = as_array("phase", phase, self._shape)
        self._energy.settle()
        self._offset.settle()
        self._update_coefficients()
        amplitude = np.sqrt(self._energy.value)
        self.set_state(amplitude * np.sin(self._phase), amplitude * np.cos(self._phase))

    def set_state(self, x: ArrayLike, v: ArrayLike) -> None:
        """Put the state anywhere, e.g. off the cycle to watch it converge."""
        self._z = np.concatenate([as_array("x", x, self._shape), as_array("v", v, self._shape)], axis=1)

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """Copies of (x, v), each (population, oscillators)."""
        n = self._shape[1]
        return self._z[:, :n].copy(), self._z[:, n:].copy()

    def phases(self) -> np.ndarray:
        """atan2(x, v) in (-pi, pi]: exact on the cycle, a good estimate near it."""
        n = self._shape[1]
        return np.arctan2(self._z[:, :n], self._z[:, n:])

    def offsets(self) -> np.ndarray:
        return self._offset.value.copy()

    def targets(self) -> np.ndarray:
        return self._offset.value + self._z[:, : self._shape[1]]

    def set_params(
        self,
        *,
        tau: ArrayLike | None = None,
        energy: ArrayLike | None = None,
        offset: ArrayLike | None = None,
        a: ArrayLike | None = None,
        b: ArrayLike | None = None,
    ) -> None:
        """tau, a and b (coupling weights, as in the constructor) take effect at once; energy and
        offset follow their smooth path. None leaves a parameter as it is."""
        square = (self._shape[0], self._shape[1], self._shape[1])
        new_a = self._a if a is None else as_array("a", a, square)
        new_b = self._b if b is None else as_array("b", b, square)
        new_tau = self._tau if tau is None else self._checked_tau(tau)
        if tau is not None or a is not None or b is not None:
            self._tau, self._a, self._b = new_tau, new_a, new_b
            self._update_coefficients()
        if energy is not None:
            self._energy.set(self._checked_energy(energy))
        if offset is not None:
            self._offset.set(as_array("offset", offset, self._shape))

    def step(self, dt: float, feedback: np.ndarray | None = None) -> None:
        check_dt(dt)
        drive = None if feedback is None else np.asarray(feedback, dtype=float) * self._inv_tau
        substeps = self._substeps(dt)
        if substeps is None:
            self._z = self._rk4(self._z, dt, drive)
        else:
            h = dt / substeps[:, None]
            for done in range(int(substeps.max())):
                self._z = np.where((substeps > done)[:, None], self._rk4(self._z, h, drive), self._z)
        energy_moving = self._energy.moving
        self._energy.step(dt)
        self._offset.step(dt)
        if energy_moving:
            self._update_coefficients()

    def _substeps(self, dt: float) -> np.ndarray | None:
        """RK4 substeps each candidate needs for dt, or None when one step suits them all."""
        n = self._shape[1]
        square = self._z * self._z
        pull_ratio = (square[:, :n] + square[:, n:]) * self._pull_per_energy  # (alpha / tau) r^2 / E
        if 3.0 * pull_ratio.max() * dt <= self.STABLE_STEP:  # the usual case, checked cheaply
            return None
        stiffness = 3.0 * pull_ratio.max(axis=1) - self._pull
        return np.clip(np.ceil(stiffness * dt / self.STABLE_STEP), 1.0, self.MAX_SUBSTEPS)

    def _rk4(self, z: np.ndarray, h: float | np.ndarray, drive: np.ndarray | None) -> np.ndarray:
        half = 0.5 * h
        k1 = self._derivative(z, drive)
        k2 = self._derivative(z + half * k1, drive)
        k3 = self._derivative(z + half * k2, drive)
        k4 = self._derivative(z + h * k3, drive)
        k2 += k3
        k2 *= 2.0
        k2 += k1
        k2 += k4
        k2 *= h / 6.0
        k2 += z
        return k2

    def _derivative(self, z: np.ndarray, drive: np.ndarray | None) -> np.ndarray:
        n = self._shape[1]
        rate = np.matmul(self._linear, z[..., None])[..., 0]
        square = z * z
        rate[:, n:] -= (square[:, :n] + square[:, n:]) * self._pull_per_energy * z[:, n:]
        if drive is not None:
            rate[:, n:] += drive
        return rate

    def _update_coefficients(self) -> None:
        """Fold everything linear in (x, v) into one (population, 2n, 2n) matrix, divided by tau:
        the x rows are v / tau, the v rows -x + coupling + the +alpha v half of the damping."""
        population, n = self._shape
        energy = np.maximum(self._energy.value, self.MIN_ENERGY)
        ratio = np.sqrt(energy[:, :, None] / energy[:, None, :])
        eye = np.eye(n)
        self._inv_tau = 1.0 / self._tau[:, None]
        self._linear = np.zeros((population, 2 * n, 2 * n))
        self._linear[:, :n, n:] = eye
        self._linear[:, n:, :n] = self._a * ratio - eye
        self._linear[:, n:, n:] = self._b * ratio + self._alpha[:, None, None] * eye
        self._linear *= self._inv_tau[:, :, None]
        self._pull = self._alpha / self._tau
        self._pull_per_energy = self._pull[:, None] / energy

    def _checked_tau(self, tau: ArrayLike) -> np.ndarray:
        return check_positive("tau", as_array("tau", tau, (self._shape[0],)))

    def _checked_energy(self, energy: ArrayLike) -> np.ndarray:
        checked = check_positive("energy", as_array("energy", energy, self._shape))
        return np.maximum(checked, self.MIN_ENERGY)
