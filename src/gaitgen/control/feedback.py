"""A gait's feedback pathways (its `[feedback]` table) for a whole population, one tick at a time.

- **Balance reflexes** (`[[feedback.reflex]]`): each adds gain x a low-passed torso signal (an
  angle or a gyroscope axis) to some joints' commands, e.g. the pitch gyro into both ankle pitch
  servos, as B-Human and rUNSWift damp sway on the real Nao.
- **Contact phase pull** (`[feedback.contact]`): at a heel strike (a foot's share of the weight
  rising through one half), the first oscillator's phase should be `phase` (`phase` +
  mirror_phase at the right foot's strike). The error e is corrected through the CPG's input s
  over the next quarter period: s_i = -(2 / pi) gain e x_i rotates every oscillator's state by
  about gain x e (a rotation of (x, v) by d changes v by -x d; s enters tau dv/dt, and over a
  quarter period, pi tau / 2, that adds up to -gain e x), so the outputs stay continuous and the
  oscillators keep their relative phases.
Gains and the strike phase are genes with ranges in the gait file.
"""

from __future__ import annotations

import numpy as np

from gaitgen.gaits import Gait
from gaitgen.robots import RobotModel
from gaitgen.sensing.keys import fsr_key, inertial_key


class GaitFeedback:
    """The reflex of `sim.closed_loop`: (sensor values (population, keys), cpg) -> (s, command offsets)."""

    def __init__(self, gait: Gait, params: dict[str, np.ndarray], robot: RobotModel, keys: tuple[str, ...]) -> None:
        index = {key: k for k, key in enumerate(keys)}
        population = np.asarray(params["tau"]).shape[0]
        dt = robot.biped.physics.control_period
        self._dt = dt
        self._tau = np.asarray(params["tau"], dtype=float)[:, None]
        self._signals = np.array([index[inertial_key(r.signal)] for r in gait.reflexes], dtype=int)
        self._smooth = np.array([dt / (r.filter_s + dt) for r in gait.reflexes])
        self._filtered = np.zeros((population, len(gait.reflexes)))
        # offsets = filtered (population, reflexes) @ weights (population, reflexes, nu)
        self._weights = np.zeros((population, len(gait.reflexes), robot.model.nu))
        for k, reflex in enumerate(gait.reflexes):
            gain = np.asarray(params[f"feedback.reflex{k}.gain"], dtype=float)
            for joint, sign in zip(reflex.joints, reflex.signs):
                self._weights[:, k, robot.joint_ids([joint])[0]] += sign * gain
        self._contact = gait.contact is not None
        if self._contact:
            self._gain = np.asarray(params["feedback.contact.gain"], dtype=float)
            self._phase = np.asarray(params["feedback.contact.phase"], dtype=float)
            self._mirror = np.asarray(params.get("mirror_phase", gait.mirror_phase), dtype=float) if gait.mirror else 0.0
            self._loads = [index[fsr_key("LFoot", "TotalWeight")], index[fsr_key("RFoot", "TotalWeight")]]
            self._share = np.full(population, 0.5)
            self._error = np.zeros(population)
            self._left = np.zeros(population)  # seconds of correction left

    def __call__(self, values: np.ndarray, cpg) -> tuple[np.ndarray | None, np.ndarray | None]:
        offsets = None
        if self._signals.size:
            self._filtered += self._smooth * (values[:, self._signals] - self._filtered)
            offsets = np.einsum("pr,prn->pn", self._filtered, self._weights)
        return (self._pull(values, cpg) if self._contact else None), offsets

    def _pull(self, values: np.ndarray, cpg) -> np.ndarray:
        left, right = values[:, self._loads[0]], values[:, self._loads[1]]
        share = left / np.maximum(left + right, 1e-6)
        strike_left = (self._share < 0.5) & (share >= 0.5)
        strike_right = (self._share > 0.5) & (share <= 0.5)
        self._share = share
        strike = strike_left | strike_right
        if strike.any():
            wanted = self._phase + np.where(strike_left, 0.0, self._mirror)
            error = np.angle(np.exp(1j * (wanted - cpg.phases()[:, 0])))
            self._error = np.where(strike, error, self._error)
            self._left = np.where(strike, 0.5 * np.pi * self._tau[:, 0], self._left)
        active = self._left > 0
        self._left = np.maximum(self._left - self._dt, 0.0)
        x, _ = cpg.state()
        return np.where(active[:, None], -(2.0 / np.pi) * (self._gain * self._error)[:, None] * x, 0.0)
