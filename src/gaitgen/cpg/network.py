"""Oscillator networks: joints, bidirectional connections, per-candidate weight matrices, mirror symmetry.

Weight convention: a[i, j] and b[i, j] couple oscillator j into oscillator i. Averaging the
equations gives for the phase difference psi = phase_j - phase_i of a coupled pair

    d psi / d(t / tau) = A cos(psi) - B sin(psi),   A = (a_ij - a_ji) / 2,  B = (b_ij + b_ji) / 2,

stable at psi = atan2(A, B). A `Connection(joint_i, joint_j, a, b)` sets a_ij = a, b_ij = b and,
unless given explicitly, the reverse a_ji = -a, b_ji = b, so that psi = atan2(a, b): b > 0 locks
in phase, b < 0 in anti-phase, a alone a quarter period (j ahead of i for a > 0), mixtures in
between. For one pair with the default rule the measured lock matches atan2(a, b) within 1e-4
rad over |a|, |b| <= 1 (the `coupling` experiment); in larger networks it is a first-order guide.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike


@dataclass(frozen=True)
class Connection:
    """A bidirectional coupling; a_back/b_back are a_ji/b_ji (None: -a and b)."""

    joint_i: str
    joint_j: str
    a: float = 0.0
    b: float = 0.0
    a_back: float | None = None
    b_back: float | None = None

    @property
    def reverse_a(self) -> float:
        return -self.a if self.a_back is None else self.a_back

    @property
    def reverse_b(self) -> float:
        return self.b if self.b_back is None else self.b_back


@dataclass(frozen=True)
class NetworkSpec:
    """One oscillator per joint and the connections between them."""

    joints: tuple[str, ...]
    connections: tuple[Connection, ...] = field(default=())

    def __post_init__(self) -> None:
        object.__setattr__(self, "joints", tuple(self.joints))
        object.__setattr__(self, "connections", tuple(self.connections))
        duplicates = sorted({j for j in self.joints if self.joints.count(j) > 1})
        if duplicates:
            raise ValueError(f"joint listed twice in the network: {duplicates[0]}")
        pairs: set[frozenset[str]] = set()
        for connection in self.connections:
            for joint in (connection.joint_i, connection.joint_j):
                if joint not in self.joints:
                    raise ValueError(f"connection {connection.joint_i}-{connection.joint_j}: unknown joint {joint}")
            if connection.joint_i == connection.joint_j:
                raise ValueError(f"self-connection of joint {connection.joint_i}")
            pair = frozenset((connection.joint_i, connection.joint_j))
            if pair in pairs:
                raise ValueError(f"joints {connection.joint_i} and {connection.joint_j} connected twice")
            pairs.add(pair)

    def index(self, joint: str) -> int:
        try:
            return self.joints.index(joint)
        except ValueError:
            raise ValueError(f"unknown joint {joint}") from None

    def weights(self, population: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """(a, b), each (population, n, n), from the connections' own weights."""
        columns = [
            np.array([getattr(c, name) for c in self.connections], dtype=float)
            for name in ("a", "b", "reverse_a", "reverse_b")
        ]
        a, b, a_back, b_back = (np.broadcast_to(col, (population, len(self.connections))) for col in columns)
        return self.weights_for(a, b, a_back, b_back)

    def weights_for(
        self,
        a: ArrayLike,
        b: ArrayLike,
        a_back: ArrayLike | None = None,
        b_back: ArrayLike | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Per-candidate weights (population, n_connections), in connection order, as (a, b)
        matrices (population, n, n). Reverse weights not given follow the default rule
        (a_ji = -a_ij, b_ji = b_ij), whatever the connections' own a_back/b_back say.
        """
        a = self._per_connection("a", a)
        b = self._per_connection("b", b)
        a_back = -a if a_back is None else self._per_connection("a_back", a_back)
        b_back = b if b_back is None else self._per_connection("b_back", b_back)
        i = np.array([self.index(c.joint_i) for c in self.connections], dtype=int)
        j = np.array([self.index(c.joint_j) for c in self.connections], dtype=int)
        return _scatter(a, a_back, i, j, len(self.joints)), _scatter(b, b_back, i, j, len(self.joints))

    def mirrored(self, flip: Collection[str] = (), prefixes: tuple[str, str] = ("L", "R")) -> NetworkSpec:
        """This side plus its mirror image: joints L* -> R* appended, every connection between
        two mirrored joints copied to the other side. A connection between a flipped and an
        unflipped joint changes sign there (flipping x_i negates the terms it exchanges).
        Cross connections (L to R) are added by the caller.
        """
        flip = _checked_flip(flip, self.joints)
        other = mirror_names(self.joints, prefixes)
        rename = dict(zip(self.joints, other))
        copies = []
        for c in self.connections:
            sign = mirror_sign(c.joint_i, c.joint_j, flip)
            copies.append(
                Connection(
                    rename[c.joint_i],
                    rename[c.joint_j],
                    sign * c.a,
                    sign * c.b,
                    None if c.a_back is None else sign * c.a_back,
                    None if c.b_back is None else sign * c.b_back,
                )
            )
        return NetworkSpec(self.joints + other, self.connections + tuple(copies))

    def _per_connection(self, name: str, weights: ArrayLike) -> np.ndarray:
        array = np.asarray(weights, dtype=float)
        if array.ndim != 2 or array.shape[1] != len(self.connections):
            raise ValueError(
                f"{name} must have shape (population, {len(self.connections)}) (one column a connection), got {array.shape}"
            )
        return array


ROLE_SIDES = ("left_", "right_")  # role names' sides (`gaitgen.robots.roles`)


def mirror_sign(joint_i: str, joint_j: str, flip: Collection[str]) -> float:
    """The sign a connection's weights take on the mirror side: -1 between a flipped and an
    unflipped joint (flipping x_i negates the terms it exchanges), +1 otherwise."""
    return -1.0 if (joint_i in flip) != (joint_j in flip) else 1.0


def _scatter(forward: np.ndarray, back: np.ndarray, i: np.ndarray, j: np.ndarray, n: int) -> np.ndarray:
    matrix = np.zeros((forward.shape[0], n, n))
    matrix[:, i, j] = forward
    matrix[:, j, i] = back
    return matrix


def mirror_names(joints: Sequence[str], prefixes: tuple[str, str] = ("L", "R")) -> tuple[str, ...]:
    """LHipPitch -> RHipPitch (a robot's own names), left_knee -> right_knee (role names, `robots.roles`);
    a joint with neither left prefix is an error (it has no mirror)."""
    source, target = prefixes
    mirrored = []
    for joint in joints:
        if joint.startswith(ROLE_SIDES[0]):
            mirrored.append(ROLE_SIDES[1] + joint[len(ROLE_SIDES[0]) :])
        elif joint.startswith(source):
            mirrored.append(target + joint[len(source) :])
        else:
            raise ValueError(f"joint {joint} starts with neither {source!r} nor {ROLE_SIDES[0]!r}, so it has no mirror image")
    return tuple(mirrored)


@dataclass(frozen=True)
class JointParams:
    """Per-joint oscillator parameters of a population, joints along axis 1.

    level is energy (limit cycle) or amplitude (sine, Fourier): mirroring never changes it.
    phase is (population, n) or, for the Fourier series, (population, n, harmonics).
    """

    joints: tuple[str, ...]
    level: np.ndarray
    offset: np.ndarray
    phase: np.ndarray


def mirror(
    side: JointParams,
    *,
    phase_offset: ArrayLike = np.pi,
    flip: Collection[str] = (),
    prefixes: tuple[str, str] = ("L", "R"),
) -> JointParams:
    """Both sides from one: the given joints followed by their mirror images.

    The mirror side's phase is phase_offset ahead (pi: half a period, as in walking); harmonic k
    of a Fourier series shifts by k * phase_offset, which is the same time shift. Joints in flip
    (e.g. the rolls, whose axes point the same way on both sides) mirror with opposite sign:
    negated offset and a further pi of phase.
    """
    flip = _checked_flip(flip, side.joints)
    flipped = np.array([joint in flip for joint in side.joints])
    lead = np.asarray(phase_offset, dtype=float).reshape(-1, *([1] * (side.phase.ndim - 1)))  # one or a candidate's
    if side.phase.ndim == 3:
        shift = lead * np.arange(1, side.phase.shape[2] + 1) + np.pi * flipped[:, None]
    else:
        shift = lead + np.pi * flipped
    return JointParams(
        joints=side.joints + mirror_names(side.joints, prefixes),
        level=np.concatenate([side.level, side.level], axis=1),
        offset=np.concatenate([side.offset, np.where(flipped, -side.offset, side.offset)], axis=1),
        phase=np.concatenate([side.phase, side.phase + shift], axis=1),
    )


def _checked_flip(flip: Collection[str], joints: Sequence[str]) -> frozenset[str]:
    for joint in flip:
        if joint not in joints:
            raise ValueError(f"flip names unknown joint {joint}")
    return frozenset(flip)
