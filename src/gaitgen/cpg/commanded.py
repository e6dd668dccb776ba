"""A command-conditioned CPG: one clock for the two legs, each joint's swing and posture affine in
the velocity command c = (vx, vy, yaw rate), so a new command changes the gait without a restart.

As in Behnke's omnidirectional walk (one central clock; motion primitives whose amplitudes the
command drives) and Ijspeert's descending drive (a tonic input sets frequency and amplitude):

    clock        two limit-cycle oscillators of unit energy, locked half a period apart (the legs)
    features     f(c) = (1, vx, vy, yaw, |vx|, |vy|, |yaw|); a right-leg joint reads the mirrored
                 command (vx, -vy, -yaw), so walking left is the mirror of walking right
    target_j     offset_j(c) + sin_j(c) x_leg + cos_j(c) v_leg + lift_j(c) max(x_leg, 0),
                 each of the four W_j . f(c)
    tau          W_tau . f(c): a faster or slower clock for another command

(x, v) of a unit limit cycle is (sin, cos) of its phase, so sin_j and cos_j set the joint's
amplitude and phase against its leg's step, and both pass smoothly through zero where a walk
changes direction. Offsets may follow a leader joint's (`follows`, as a gait's offset_follows).
The lift is Behnke's leg shortening: a half wave, on in one half of the leg's step only (the swing,
once the other terms have put the step there), and it follows as the offsets do, so a knee's lift
with the hip and ankle pitch following at -0.5 raises the foot and keeps it parallel to the floor.
Everything is vectorised over the population; the clock is `LimitCycle`, so the contact phase
pull of a gait's feedback acts on it as on any gait's first oscillator.
"""

from __future__ import annotations

import numpy as np

from gaitgen.cpg.limit_cycle import LimitCycle

FEATURES = ("base", "vx", "vy", "yaw", "abs_vx", "abs_vy", "abs_yaw")
MIRRORED = np.array([1.0, 1.0, -1.0, -1.0, 1.0, 1.0, 1.0])  # features of the mirrored command
TAU_MIN = 0.03  # s: a period of 0.19 s, faster than any Nao step; keeps a command's tau positive


def features(command: np.ndarray) -> np.ndarray:
    """f(c) (rows, len(FEATURES)) of commands (rows, 3)."""
    c = np.atleast_2d(np.asarray(command, dtype=float))
    return np.concatenate([np.ones((c.shape[0], 1)), c, np.abs(c)], axis=1)


class CommandedCPG:
    """A population's commanded gait: coefficients (population, joints, FEATURES) of each joint's
    offset, sin and cos terms, `tau` (population, FEATURES), `leg` (joints,) 0 left / 1 right clock,
    `mirrored` (joints,) whether the joint reads the mirrored command, `follows` (joints, joints)
    with follows[j, k] = factor of joint k's offset (and lift) added to joint j's; `lift` as the
    others' coefficients, or None (no lift: the terms are not computed)."""

    def __init__(self, tau: np.ndarray, offset: np.ndarray, sine: np.ndarray, cosine: np.ndarray,
                 leg: np.ndarray, mirrored: np.ndarray, follows: np.ndarray, *, alpha: float = 2.0,
                 lock: float = 0.5, lift: np.ndarray | None = None) -> None:
        self._tau_w = np.asarray(tau, dtype=float)
        self._w = np.stack([offset, sine, cosine], axis=1).astype(float)  # (population, 3, joints, features)
        # apart from `_w`, and skipped when zero: a gait without a lift computes exactly as before it
        self._lift_w = None if lift is None or not np.any(lift) else np.asarray(lift, dtype=float)
        population, _, joints, _ = self._w.shape
        self._leg = np.asarray(leg, dtype=int)
        self._sign = np.where(np.asarray(mirrored, dtype=bool)[:, None], MIRRORED[None], 1.0)  # (joints, features)
        self._follow = np.eye(joints) + np.asarray(follows, dtype=float)
        cross = np.array([[0.0, -lock], [-lock, 0.0]])  # velocity coupling b < 0: the legs in anti-phase
        self.clock = LimitCycle(self._tau_now(np.zeros((population, 3))), np.ones((population, 2)), 0.0,
                                a=np.zeros((population, 2, 2)), b=np.broadcast_to(cross, (population, 2, 2)),
                                alpha=alpha, phase=np.array([0.0, np.pi]))
        self._shape = (population, joints)
        self._command = np.full((population, 3), np.nan)  # none yet: the first set_command computes everything
        self.set_command(np.zeros((population, 3)))

    @property
    def shape(self) -> tuple[int, int]:
        return self._shape

    @property
    def tau(self) -> np.ndarray:
        return self.clock.tau

    @property
    def command(self) -> np.ndarray:
        return self._command.copy()

    def _tau_now(self, command: np.ndarray) -> np.ndarray:
        return np.maximum(np.einsum("pf,pf->p", self._tau_w, features(command)), TAU_MIN)

    def set_command(self, command: np.ndarray) -> None:
        """The command (population, 3) the gait follows from now; the clock's tau changes at once
        (its state is continuous, so the output bends), the terms with the command."""
        command = np.broadcast_to(np.asarray(command, dtype=float), (self._shape[0], 3))
        if np.array_equal(command, self._command):
            return  # the usual tick once a slew is over: nothing to recompute
        command = command.copy()
        self._command = command
        f = features(command)[:, None, :] * self._sign[None]  # (population, joints, features)
        levels = np.einsum("pkjf,pjf->pkj", self._w, f)
        self._offset = levels[:, 0] @ self._follow.T
        self._sine, self._cosine = levels[:, 1], levels[:, 2]
        if self._lift_w is not None:
            self._lift = np.einsum("pjf,pjf->pj", self._lift_w, f) @ self._follow.T
        tau = self._tau_now(command)
        if not np.array_equal(tau, self.clock.tau):
            self.clock.set_params(tau=tau)

    def reset(self, phase=None) -> None:
        self.clock.reset(phase)

    def phases(self) -> np.ndarray:
        """The clock's phases (population, 2): the left leg's, the right leg's."""
        return self.clock.phases()

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """The clock's (x, v), each (population, 2)."""
        return self.clock.state()

    def step(self, dt: float, feedback: np.ndarray | None = None) -> None:
        """Advance the clock; feedback (population, 2) is its input s."""
        self.clock.step(dt, feedback)

    def targets(self) -> np.ndarray:
        x, v = self.clock.state()
        legs = x[:, self._leg]
        targets = self._offset + self._sine * legs + self._cosine * v[:, self._leg]
        if self._lift_w is not None:
            targets += self._lift * np.maximum(legs, 0.0)
        return targets
