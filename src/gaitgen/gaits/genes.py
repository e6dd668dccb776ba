"""A gait's genes for one oscillator model, and the population's CPG they build.

    genome = Genome.of(gait, "limit-cycle")
    cpg = genome.cpg(unit_genes)          # (population, n) in [0, 1] -> one CPG for the population

The layout: tau, then per side joint its offset and amplitude(s), then the model's own genes
(limit cycle: a and b of every in-leg connection; sine and Fourier: phases).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gaitgen.cpg import Fourier, JointParams, LimitCycle, Sine, mirror, mirror_names
from gaitgen.cpg.base import Oscillator
from gaitgen.cpg.network import mirror_sign
from gaitgen.errors import UsageError
from gaitgen.gaits.command_genes import command_cpg, command_gene_names
from gaitgen.gaits.file import Gait

OSCILLATORS = ("limit-cycle", "sine", "fourier")
FOURIER_HARMONICS = 2


@dataclass(frozen=True)
class Gene:
    name: str
    low: float
    high: float


@dataclass(frozen=True)
class Codec:
    """Gene names and ranges, in vector order; genes live in [0, 1] for the optimiser."""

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
        """Named values -> unit genes (n,); names missing are an error."""
        missing = [n for n in self.names if n not in params]
        if missing:
            raise UsageError(f"parameters missing: {', '.join(missing)}")
        values = np.array([params[n] for n in self.names], dtype=float)
        return (values - self.low) / (self.high - self.low)


def check_kind(kind: str) -> None:
    if kind not in OSCILLATORS:
        raise UsageError(f"unknown oscillator {kind!r} (known: {', '.join(OSCILLATORS)})")


def offset_gene(gait: Gait, joint: str) -> str:
    """A following joint's gene is its offset *relative* to factor x its leader's offset."""
    return f"{joint}.offset_delta" if joint in gait.offset_follows else f"{joint}.offset"


def offsets(gait: Gait, params: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Each side joint's offset (the posture it swings about), followers resolved."""
    resolved = {j: np.asarray(params[f"{j}.offset"], dtype=float) for j in gait.side_joints if j not in gait.offset_follows}
    for joint, (leader, factor) in gait.offset_follows.items():
        resolved[joint] = np.asarray(params[f"{joint}.offset_delta"], dtype=float) + factor * resolved[leader]
    return resolved


def _codec(gait: Gait, kind: str) -> Codec:
    genes = [Gene("tau", *gait.tau_range)]
    if gait.mirror_phase_range:
        genes.append(Gene("mirror_phase", *gait.mirror_phase_range))
    for joint in gait.side_joints:
        genes.append(Gene(offset_gene(gait, joint), *gait.offset_ranges[joint]))
        low, high = gait.amplitude_ranges[joint]
        if kind == "fourier":
            share = 1.0 / FOURIER_HARMONICS  # so the sum of harmonics stays in the range
            genes += [Gene(f"{joint}.amplitude{k}", 0.0, high * share) for k in range(1, FOURIER_HARMONICS + 1)]
        else:
            genes.append(Gene(f"{joint}.amplitude", low, high))
    if gait.command is not None:  # a command gait: its clock has no coupling genes, its terms do the rest
        genes += [Gene(name, *span) for name, span in command_gene_names(gait)]
    elif kind == "limit-cycle":
        for i, j in gait.connections:
            genes += [Gene(f"{i}-{j}.a", *gait.coupling_range), Gene(f"{i}-{j}.b", *gait.coupling_range)]
    else:  # open-loop phases; the first joint's (first harmonic) phase is the reference, 0
        harmonics = range(1, FOURIER_HARMONICS + 1) if kind == "fourier" else (1,)
        suffix = (lambda k: f"{k}") if kind == "fourier" else (lambda k: "")
        for index, joint in enumerate(gait.side_joints):
            genes += [Gene(f"{joint}.phase{suffix(k)}", -math.pi, math.pi)
                      for k in harmonics if not (index == 0 and k == 1)]
    if gait.contact is not None:
        genes += [Gene("feedback.contact.gain", *gait.contact.gain_range),
                  Gene("feedback.contact.phase", *gait.contact.phase_range)]
    genes += [Gene(f"feedback.reflex{k}.gain", *r.gain_range) for k, r in enumerate(gait.reflexes)]
    return Codec(tuple(genes))


def _check_connected(gait: Gait) -> None:
    """Limit cycles lock their phases only through connections: one left out keeps whatever
    phase it starts with, so every oscillator must be reachable from the first."""
    network = gait.network
    reached, frontier = {network.joints[0]}, [network.joints[0]]
    while frontier:
        joint = frontier.pop()
        for c in network.connections:
            for a, b in ((c.joint_i, c.joint_j), (c.joint_j, c.joint_i)):
                if a == joint and b not in reached:
                    reached.add(b)
                    frontier.append(b)
    alone = [j for j in network.joints if j not in reached]
    if alone:
        raise UsageError(f"gait {gait.name}: joint {alone[0]} is coupled to no other oscillator of the network "
                         "(add a [[network.connection]] or [[network.cross]] that reaches it)")


def _mirrored(gait: Gait, side: JointParams, lead) -> JointParams:
    """The network's joint parameters: the paired side joints, their mirror, the unmirrored ones."""
    if not gait.mirror:
        return side
    pick = lambda names: [gait.side_joints.index(j) for j in names]  # noqa: E731
    paired, single = pick(gait.paired), pick(gait.unmirrored)
    both = mirror(JointParams(gait.paired, side.level[:, paired], side.offset[:, paired], side.phase[:, paired]),
                  phase_offset=lead, flip=gait.flip)
    return JointParams(both.joints + gait.unmirrored,
                       *(np.concatenate([getattr(both, k), getattr(side, k)[:, single]], axis=1)
                         for k in ("level", "offset", "phase")))


def _locked_at_the_mirror(gait: Gait, c, lead: np.ndarray) -> tuple[np.ndarray, ...]:
    """A cross connection from a joint to its own mirror when the mirror's lead is a gene: the
    weights keep the file's strength |(a, b)| and lock the pair where the mirror starts it,
    psi = atan2(a, b) = lead (+ pi for a flipped joint, see `cpg.network.mirror`)."""
    strength = float(np.hypot(c.a, c.b))
    psi = lead + (np.pi if c.joint_i in gait.flip else 0.0)
    a, b = strength * np.sin(psi), strength * np.cos(psi)
    return a, b, -a, b


@dataclass(frozen=True)
class Genome:
    """One gait with one oscillator model: the gene layout and the CPG factory."""

    gait: Gait
    kind: str
    codec: Codec

    @classmethod
    def of(cls, gait: Gait, kind: str) -> Genome:
        """The genome, after building one CPG from mid-range genes: a gait that parses but cannot
        build is refused here, before a run writes anything."""
        check_kind(kind)
        if gait.command is not None and kind != "limit-cycle":
            raise UsageError(f"gait {gait.name}: a [command] gait runs on the limit-cycle clock, not the {kind} oscillator")
        if kind == "limit-cycle":
            if gait.command is None:
                _check_connected(gait)
        elif gait.contact is not None:
            raise UsageError(f"gait {gait.name}: [feedback.contact] needs the limit-cycle oscillator (the {kind} "
                             "oscillator has no input to pull its phase)")
        genome = cls(gait, kind, _codec(gait, kind))
        try:
            genome.cpg(np.full((1, genome.size), 0.5))
        except (ValueError, KeyError) as error:
            raise UsageError(f"gait {gait.name}: cannot build a {kind} CPG from it ({error})") from None
        return genome

    @property
    def size(self) -> int:
        return len(self.codec.genes)

    def decode(self, unit: np.ndarray) -> dict[str, np.ndarray]:
        return self.codec.decode(unit)

    def cpg(self, unit: np.ndarray) -> Oscillator:
        """The population's CPG for unit genes (population, n)."""
        return self.build(self.codec.decode(unit))

    def build(self, params: dict[str, np.ndarray]) -> Oscillator:
        """The population's CPG for decoded parameters (columns of shape (population,))."""
        gait, kind = self.gait, self.kind
        if gait.command is not None:
            return command_cpg(gait, params, offset_gene)
        tau = np.asarray(params["tau"], dtype=float)
        population = tau.shape[0]
        column = lambda name: np.asarray(params.get(name, np.zeros(population)), dtype=float)  # noqa: E731
        resolved = offsets(gait, params)
        offset = np.stack([resolved[j] for j in gait.side_joints], axis=1)
        if kind == "fourier":
            harmonics = range(1, FOURIER_HARMONICS + 1)
            level = np.stack([np.stack([column(f"{j}.amplitude{k}") for k in harmonics], axis=1)
                              for j in gait.side_joints], axis=1)
            phase = np.stack([np.stack([column(f"{j}.phase{k}") for k in harmonics], axis=1)
                              for j in gait.side_joints], axis=1)
        else:
            level = np.stack([column(f"{j}.amplitude") for j in gait.side_joints], axis=1)
            phase = np.stack([column(f"{j}.phase") for j in gait.side_joints], axis=1)
        lead = column("mirror_phase") if gait.mirror_phase_range else gait.mirror_phase
        both = _mirrored(gait, JointParams(gait.side_joints, level, offset, phase), lead)
        if kind == "limit-cycle":
            a, b = self._weights(column)
            return LimitCycle(tau, both.level**2, both.offset, a=a, b=b, alpha=gait.alpha, phase=both.phase)
        if kind == "sine":
            return Sine(tau, both.level, both.offset, phase=both.phase)
        return Fourier(tau, both.level, both.offset, phase=both.phase)

    def _weights(self, column) -> tuple[np.ndarray, np.ndarray]:
        """Weight matrices of the full network: each connection's weights found by its joints.

        An in-leg connection takes its genes; its mirror copy takes them times the mirror sign
        (`cpg.network.mirror_sign`, the rule `NetworkSpec.mirrored` uses); a cross connection
        keeps the fixed weights the gait file gives it.
        """
        gait = self.gait
        network = gait.network
        population = column("tau").shape[0]
        genes = {(i, j): (column(f"{i}-{j}.a"), column(f"{i}-{j}.b"), 1.0) for i, j in gait.connections}
        if gait.mirror:
            rename = dict(zip(gait.paired, mirror_names(gait.paired)))
            for i, j in gait.connections:
                if i in rename and j in rename:  # a connection to an unmirrored joint has no copy
                    a, b, _ = genes[(i, j)]
                    genes[(rename[i], rename[j])] = (a, b, mirror_sign(i, j, gait.flip))
        cols: dict[str, list[np.ndarray]] = {"a": [], "b": [], "a_back": [], "b_back": []}
        for c in network.connections:
            if (c.joint_i, c.joint_j) in genes:
                a, b, sign = genes[(c.joint_i, c.joint_j)]
                values = (sign * a, sign * b, -sign * a, sign * b)
            elif gait.mirror_phase_range and c.joint_j == mirror_names([c.joint_i])[0]:
                values = _locked_at_the_mirror(gait, c, column("mirror_phase"))
            else:
                values = tuple(np.full(population, w) for w in (c.a, c.b, c.reverse_a, c.reverse_b))
            for key, value in zip(cols, values):
                cols[key].append(value)
        if not network.connections:
            return network.weights(population)
        a, b, a_back, b_back = (np.stack(cols[k], axis=1) for k in cols)
        return network.weights_for(a, b, a_back, b_back)
