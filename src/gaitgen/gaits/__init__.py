"""Gaits as data: which joints oscillate, how they are connected, the genes and their ranges.

A gait file (TOML) is shipped in this folder or given as a path. `Gait.codec(kind)` gives
the gene layout for one oscillator model and `Gait.oscillator(kind, params)` builds the
whole population's CPG from decoded parameters.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from gaitgen.cpg import Connection, Fourier, JointParams, LimitCycle, NetworkSpec, Sine, mirror
from gaitgen.errors import UsageError

OSCILLATORS = ("limit-cycle", "sine", "fourier")
FOURIER_HARMONICS = 2


@dataclass(frozen=True)
class Gene:
    name: str
    low: float
    high: float


@dataclass(frozen=True)
class Codec:
    """The genes of one gait with one oscillator model: names and ranges, in vector order."""

    genes: tuple[Gene, ...]

    @property
    def names(self) -> list[str]:
        return [g.name for g in self.genes]

    @property
    def low(self) -> np.ndarray:
        return np.array([g.low for g in self.genes])

    @property
    def high(self) -> np.ndarray:
        return np.array([g.high for g in self.genes])

    def decode(self, unit: np.ndarray) -> dict[str, np.ndarray]:
        """Unit genes (population, n) in [0, 1] -> named parameter columns (population,)."""
        unit = np.clip(np.atleast_2d(unit), 0.0, 1.0)
        values = self.low + unit * (self.high - self.low)
        return {name: values[:, i] for i, name in enumerate(self.names)}

    def encode(self, params: dict[str, float]) -> np.ndarray:
        """Named values -> unit genes (n,); names missing or unknown are an error."""
        missing = [n for n in self.names if n not in params]
        if missing:
            raise UsageError(f"parameters missing: {', '.join(missing)}")
        values = np.array([params[n] for n in self.names], dtype=float)
        return (values - self.low) / (self.high - self.low)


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

    @property
    def joints(self) -> tuple[str, ...]:
        """Every oscillated joint, in oscillator order (one side, then its mirror)."""
        return self.network.joints

    @property
    def network(self) -> NetworkSpec:
        side = NetworkSpec(self.side_joints, tuple(Connection(i, j) for i, j in self.connections))
        full = side.mirrored(self.flip) if self.mirror else side
        return NetworkSpec(full.joints, full.connections + self.cross)

    @property
    def target_direction(self) -> np.ndarray:
        direction = np.asarray(self.target, dtype=float)
        return direction / np.linalg.norm(direction)

    def codec(self, kind: str) -> Codec:
        """Gene layout: tau, then per side joint its amplitude(s) and offset, then the model's own."""
        _check_kind(kind)
        genes = [Gene("tau", *self.tau_range)]
        for joint in self.side_joints:
            genes.append(Gene(self.offset_gene(joint), *self.offset_ranges[joint]))
            low, high = self.amplitude_ranges[joint]
            if kind == "fourier":
                share = 1.0 / FOURIER_HARMONICS  # so the sum of harmonics stays in the range
                genes += [Gene(f"{joint}.amplitude{k}", 0.0, high * share) for k in range(1, FOURIER_HARMONICS + 1)]
            else:
                genes.append(Gene(f"{joint}.amplitude", low, high))
        if kind == "limit-cycle":
            for i, j in self.connections:
                genes += [Gene(f"{i}-{j}.a", *self.coupling_range), Gene(f"{i}-{j}.b", *self.coupling_range)]
        else:  # open-loop phases; the first joint's (first harmonic) phase is the reference, 0
            for index, joint in enumerate(self.side_joints):
                harmonics = range(1, FOURIER_HARMONICS + 1) if kind == "fourier" else (1,)
                for k in harmonics:
                    if index == 0 and k == 1:
                        continue
                    suffix = f"{k}" if kind == "fourier" else ""
                    genes.append(Gene(f"{joint}.phase{suffix}", -math.pi, math.pi))
        return Codec(tuple(genes))

    def offset_gene(self, joint: str) -> str:
        """A following joint's gene is its offset *relative* to factor x its leader's offset."""
        return f"{joint}.offset_delta" if joint in self.offset_follows else f"{joint}.offset"

    def offsets(self, params: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Each side joint's offset (the posture it swings about), followers resolved."""
        resolved = {j: np.asarray(params[f"{j}.offset"], dtype=float) for j in self.side_joints if j not in self.offset_follows}
        for joint, (leader, factor) in self.offset_follows.items():
            resolved[joint] = np.asarray(params[f"{joint}.offset_delta"], dtype=float) + factor * resolved[leader]
        return resolved

    def oscillator(self, kind: str, params: dict[str, np.ndarray]):
        """The population's CPG for decoded parameters (columns of shape (population,))."""
        _check_kind(kind)
        tau = np.asarray(params["tau"], dtype=float)
        population = tau.shape[0]
        column = lambda name: np.asarray(params.get(name, np.zeros(population)), dtype=float)  # noqa: E731
        resolved = self.offsets(params)
        offset = np.stack([resolved[j] for j in self.side_joints], axis=1)
        if kind == "fourier":
            level = np.stack(
                [np.stack([column(f"{j}.amplitude{k}") for k in range(1, FOURIER_HARMONICS + 1)], axis=1)
                 for j in self.side_joints], axis=1)
            phase = np.stack(
                [np.stack([column(f"{j}.phase{k}") for k in range(1, FOURIER_HARMONICS + 1)], axis=1)
                 for j in self.side_joints], axis=1)
        else:
            level = np.stack([column(f"{j}.amplitude") for j in self.side_joints], axis=1)
            phase = np.stack([column(f"{j}.phase") for j in self.side_joints], axis=1)
        side = JointParams(self.side_joints, level, offset, phase)
        both = mirror(side, phase_offset=self.mirror_phase, flip=self.flip) if self.mirror else side
        if kind == "limit-cycle":
            network = self.network
            n_side = len(self.connections)
            a_side = np.stack([column(f"{i}-{j}.a") for i, j in self.connections], axis=1).reshape(population, n_side)
            b_side = np.stack([column(f"{i}-{j}.b") for i, j in self.connections], axis=1).reshape(population, n_side)
            a, b = _connection_weights(self, network, a_side, b_side)
            return LimitCycle(tau, both.level**2, both.offset, a=a, b=b, alpha=self.alpha, phase=both.phase)
        if kind == "sine":
            return Sine(tau, both.level, both.offset, phase=both.phase)
        return Fourier(tau, both.level, both.offset, phase=both.phase)

    def to_dict(self) -> dict[str, Any]:
        return tomllib.loads(self.source)


def _connection_weights(gait: Gait, network: NetworkSpec, a_side: np.ndarray, b_side: np.ndarray):
    """Weight matrices: in-leg genes (copied to the mirror leg), then the fixed cross weights."""
    population = a_side.shape[0]
    copies = 2 if gait.mirror else 1
    flip = set(gait.flip)
    signs = np.array([-1.0 if (i in flip) != (j in flip) else 1.0 for i, j in gait.connections])
    a_cols = [a_side] + ([a_side * signs] if copies == 2 else [])
    b_cols = [b_side] + ([b_side * signs] if copies == 2 else [])
    a = np.concatenate(a_cols + [np.tile([c.a for c in gait.cross], (population, 1))], axis=1)
    b = np.concatenate(b_cols + [np.tile([c.b for c in gait.cross], (population, 1))], axis=1)
    a_back = np.concatenate([-col for col in a_cols] + [np.tile([c.reverse_a for c in gait.cross], (population, 1))], axis=1)
    b_back = np.concatenate(b_cols + [np.tile([c.reverse_b for c in gait.cross], (population, 1))], axis=1)
    return network.weights_for(a, b, a_back, b_back)


def _check_kind(kind: str) -> None:
    if kind not in OSCILLATORS:
        raise UsageError(f"unknown oscillator {kind!r} (known: {', '.join(OSCILLATORS)})")


def available() -> list[str]:
    return sorted(p.name.removesuffix(".toml") for p in resources.files(__name__).iterdir() if p.name.endswith(".toml"))


def load_gait(name_or_path: str, joint_names: tuple[str, ...] | None = None) -> Gait:
    """A shipped gait by name, or a TOML file by path; every error names the gait and the field."""
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        if not path.is_file():
            raise UsageError(f"gait file {name_or_path} not found")
        text, label = path.read_text(), str(path)
    else:
        shipped = resources.files(__name__) / f"{name_or_path}.toml"
        if not shipped.is_file():
            raise UsageError(f"unknown gait {name_or_path!r} (shipped: {', '.join(available())}; or give a .toml path)")
        text, label = shipped.read_text(), name_or_path
    return parse_gait(text, label, joint_names)


def parse_gait(text: str, label: str, joint_names: tuple[str, ...] | None = None) -> Gait:
    """A gait from TOML text (a shipped file, a user's file, or the copy inside a best.json)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise UsageError(f"gait {label}: not valid TOML ({error})") from None
    try:
        gait = _parse(data, text)
    except KeyError as error:
        raise UsageError(f"gait {label}: missing field {error.args[0]}") from None
    except (TypeError, ValueError) as error:
        raise UsageError(f"gait {label}: {error}") from None
    _validate(gait, label, joint_names)
    return gait


def _range(value: Any, field: str) -> tuple[float, float]:
    if not (isinstance(value, list) and len(value) == 2 and all(isinstance(v, (int, float)) for v in value)):
        raise ValueError(f"{field} must be a [low, high] pair of numbers, got {value!r}")
    low, high = float(value[0]), float(value[1])
    if not low < high:
        raise ValueError(f"{field} range is empty or inverted: [{low:g}, {high:g}]")
    return low, high


def _parse(data: dict[str, Any], source: str) -> Gait:
    network, genes = data["network"], data["genes"]
    side = tuple(network["joints"])
    return Gait(
        name=str(data["name"]),
        description=str(data.get("description", "")),
        target=tuple(float(v) for v in data["target"]),  # type: ignore[arg-type]
        side_joints=side,
        mirror=bool(network.get("mirror", False)),
        mirror_phase=float(network.get("mirror_phase", math.pi)),
        flip=tuple(network.get("flip", ())),
        alpha=float(network.get("alpha", 1.0)),
        connections=tuple(tuple(c["joints"]) for c in network.get("connection", ())),  # type: ignore[misc]
        cross=tuple(
            Connection(c["joints"][0], c["joints"][1], float(c.get("a", 0.0)), float(c.get("b", 0.0)))
            for c in network.get("cross", ())
        ),
        tau_range=_range(genes["tau"], "genes.tau"),
        coupling_range=_range(genes.get("coupling", [-1.0, 1.0]), "genes.coupling"),
        amplitude_ranges={j: _range(genes["amplitude"][j], f"genes.amplitude.{j}") for j in side},
        offset_ranges={j: _range(genes["offset"][j], f"genes.offset.{j}") for j in side},
        offset_follows={
            j: (str(rule[0]), float(rule[1])) for j, rule in genes.get("offset_follows", {}).items()
        },
        source=source,
        heading_weight=float(data.get("fitness", {}).get("heading_weight", 0.0)),
    )


def _validate(gait: Gait, label: str, joint_names: tuple[str, ...] | None) -> None:
    if len(gait.target) != 2 or not np.linalg.norm(gait.target) > 0:
        raise UsageError(f"gait {label}: target must be a non-zero [x, y] direction")
    if gait.alpha <= 0:
        raise UsageError(f"gait {label}: network.alpha must be > 0")
    if not gait.heading_weight >= 0:
        raise UsageError(f"gait {label}: fitness.heading_weight must be >= 0")
    if gait.tau_range[0] <= 0:
        raise UsageError(f"gait {label}: genes.tau must be > 0")
    try:
        network = gait.network
    except ValueError as error:
        raise UsageError(f"gait {label}: {error}") from None
    for joint, (leader, _) in gait.offset_follows.items():
        if joint not in gait.side_joints or leader not in gait.side_joints:
            raise UsageError(f"gait {label}: genes.offset_follows.{joint} names a joint not in network.joints")
        if leader in gait.offset_follows:
            raise UsageError(f"gait {label}: genes.offset_follows.{joint} follows {leader}, which follows another joint")
    if joint_names is not None:
        unknown = [j for j in network.joints if j not in joint_names]
        if unknown:
            raise UsageError(f"gait {label}: unknown joint {unknown[0]} (not a joint of the robot)")
