"""The gait: which joints oscillate, how they connect, the gene ranges (what a gait file says).

`gaits.file` reads one from TOML; `gaits.robot_fit` fits it to a robot; `gaits.genes` turns it
into genes and a CPG. Joints are named by role (`robots.roles`: left_hip_pitch, ...) or by a
robot's own names.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from typing import Any

import numpy as np

from gaitgen.cpg import Connection, NetworkSpec
from gaitgen.gaits.command import CommandBox


@dataclass(frozen=True)
class Contact:
    """At each heel strike, pull the first oscillator's phase toward `phase` (a gene) by `gain` (a gene)."""

    gain_range: tuple[float, float]
    phase_range: tuple[float, float]


@dataclass(frozen=True)
class Reflex:
    """Command offset of `joints` (times `signs`) = gain (a gene) x low-passed InertialSensor `signal`."""

    signal: str
    joints: tuple[str, ...]
    signs: tuple[float, ...]
    gain_range: tuple[float, float]
    filter_s: float


@dataclass(frozen=True)
class Gait:
    name: str
    description: str
    target: tuple[float, float]
    side_joints: tuple[str, ...]
    mirror: bool
    mirror_phase: float
    flip: tuple[str, ...]
    alpha: float
    connections: tuple[tuple[str, str], ...]
    cross: tuple[Connection, ...]
    tau_range: tuple[float, float]
    coupling_range: tuple[float, float]
    amplitude_ranges: dict[str, tuple[float, float]]
    offset_ranges: dict[str, tuple[float, float]]
    offset_follows: dict[str, tuple[str, float]]
    source: str
    heading_weight: float = 0.0  # fitness penalty per radian of heading change, m/rad ([fitness] table)
    contact: Contact | None = None  # [feedback.contact]: heel strikes pull the CPG's phase
    reflexes: tuple[Reflex, ...] = ()  # [[feedback.reflex]]: sensor -> command offsets
    worlds: int = 1  # [worlds] count: each candidate is scored in the nominal world and worlds - 1 drawn ones
    world_ranges: tuple[tuple[str, tuple[float, float]], ...] = ()  # [worlds] ranges other than the defaults
    bump_field: str = "strip"  # [worlds] bump_field: the drawn bumps' field, a strip ahead or "around" the start
    bump_count: int | None = None  # [worlds] bump_count: its boxes (None: as dense as the default strip's 60)
    worlds_worst: int = 0  # [worlds] worst: fitness is the mean of a candidate's this many worst worlds (0: all)
    worlds_ramp: int = 0  # [worlds] ramp_generations: drawn ranges grow from the nominal world's over these (0: full)
    unmirrored: tuple[str, ...] = ()  # side joints oscillated once, not mirrored (the Nao's one HipYawPitch motor)
    turn: float = 0.0  # [fitness] turn: +1 left, -1 right: scored on heading change, not on travel
    drift_weight: float = 0.0  # [fitness] drift_weight: a turning gait's penalty, rad per m travelled
    mirror_phase_range: tuple[float, float] | None = None  # [genes] mirror_phase: the mirror's lead is a gene
    sprint: tuple[float, ...] = ()  # [sprint]: the CPG tau's factor in each equal segment of an episode
    command: CommandBox | None = None  # [command]: a walk engine's velocity box and command genes
    max_drift_share: float | None = None  # [fitness]: a champion's 30 s drift, at most this share of its distance
    must_stop: bool = False  # [fitness]: a champion must come to stand from a soft stop (`evolve.champion`)

    @property
    def closed_loop(self) -> bool:
        return self.contact is not None or bool(self.reflexes)

    @property
    def joints(self) -> tuple[str, ...]:
        """Every oscillated joint, in oscillator order (one side, its mirror, then the unmirrored)."""
        return self.network.joints

    @property
    def paired(self) -> tuple[str, ...]:
        """The side joints that the mirror copies to the other leg."""
        return tuple(j for j in self.side_joints if j not in self.unmirrored)

    @property
    def network(self) -> NetworkSpec:
        paired = self.paired
        inner = tuple(Connection(i, j) for i, j in self.connections if i in paired and j in paired)
        to_single = tuple(Connection(i, j) for i, j in self.connections if not (i in paired and j in paired))
        side = NetworkSpec(paired, inner)
        full = side.mirrored(self.flip) if self.mirror else side
        return NetworkSpec(full.joints + self.unmirrored, full.connections + to_single + self.cross)

    @property
    def target_direction(self) -> np.ndarray:
        direction = np.asarray(self.target, dtype=float)
        return direction / np.linalg.norm(direction)

    def to_dict(self) -> dict[str, Any]:
        return tomllib.loads(self.source)


def offset_interval(gait: Gait, joint: str) -> tuple[float, float]:
    """The postures a joint's offset gene can give: a follower's is relative to its leader's."""
    (low, high), (leader, factor) = gait.offset_ranges[joint], gait.offset_follows.get(joint, (joint, 0.0))
    ends = [factor * v for v in gait.offset_ranges[leader]]
    return low + min(ends), high + max(ends)
