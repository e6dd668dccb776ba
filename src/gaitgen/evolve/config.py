"""A run's configuration: the options, what a resumed run must share, and reading it back from a run directory."""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gaitgen.errors import UsageError
from gaitgen.evolve.files import read_checkpoint, read_run_toml
from gaitgen.evolve.optimizers import OPTIMIZERS
from gaitgen.gaits import OSCILLATORS, Gait, Genome, load_gait
from gaitgen.robots import DEFAULT_ROBOT, biped, load

BACKENDS = ("local", "ray")
# What a resumed run must share with the run it continues (generations may grow).
RESUME_KEYS = ("robot", "gait", "optimizer", "oscillator", "population", "seed", "episode_s", "validate_s", "settle_s",
                "worlds", "start_noise_rad")


@dataclass(frozen=True)
class RunConfig:
    gait: str = "frontal"
    robot: str = DEFAULT_ROBOT
    optimizer: str = "cma"
    oscillator: str = "limit-cycle"
    population: int | None = None  # None: 2 x the number of genes (the thesis' rule)
    generations: int = 100
    seed: int = 0
    workers: int = max(1, os.cpu_count() or 1)
    backend: str = "local"
    address: str | None = None
    episode_s: float = 10.0
    settle_s: float = 0.5
    validate_s: float = 30.0
    worlds: int | None = None  # None: the gait's [worlds] count (1: the nominal world only)
    start_noise_rad: float = 1e-4  # each generation's episodes start with joint angles off by N(0, this); 0: exact
    budget_s: float | None = None  # wall time: no generation starts after this much (a fixed-budget comparison)

    def check(self) -> None:
        biped(self.robot)  # an unknown robot, or a role map with a mistake: one line
        if self.optimizer not in OPTIMIZERS:
            raise UsageError(f"unknown optimizer {self.optimizer!r} (known: {', '.join(OPTIMIZERS)})")
        if self.oscillator not in OSCILLATORS:
            raise UsageError(f"unknown oscillator {self.oscillator!r} (known: {', '.join(OSCILLATORS)})")
        if self.backend not in BACKENDS:
            raise UsageError(f"unknown backend {self.backend!r} (known: {', '.join(BACKENDS)})")
        if self.population is not None and self.population < 2:
            raise UsageError(f"--population must be >= 2, got {self.population}")
        if self.generations < 1:
            raise UsageError(f"--generations must be >= 1, got {self.generations}")
        if self.workers < 1:
            raise UsageError(f"--workers must be >= 1, got {self.workers}")
        if not self.episode_s > 0:
            raise UsageError(f"--episode must be > 0 seconds, got {self.episode_s}")
        if self.worlds is not None and self.worlds < 1:
            raise UsageError(f"--worlds must be >= 1, got {self.worlds}")
        if not 0 <= self.start_noise_rad <= 0.01:
            raise UsageError(f"--start-noise must be in [0, 0.01] rad, got {self.start_noise_rad}")
        if self.budget_s is not None and not self.budget_s > 0:
            raise UsageError(f"--budget must be > 0 minutes, got {self.budget_s / 60:g}")
        if not self.validate_s > 0:
            raise UsageError(f"--validate must be > 0 seconds, got {self.validate_s}")


def resolved(config: RunConfig, gait: Gait, genome: Genome) -> RunConfig:
    """The defaults that depend on the gait filled in: population 2 x genes, the gait's world count."""
    return dataclasses.replace(config, population=config.population or 2 * genome.size,
                               worlds=config.worlds or gait.worlds)


def resolved_config(config: RunConfig) -> RunConfig:
    """`config` as a run records it (what `differing_setting` compares)."""
    gait = load_gait(config.gait, load(config.robot))
    return resolved(config, gait, Genome.of(gait, config.oscillator))


def resumed_config(out: Path, given: dict[str, Any]) -> RunConfig:
    """The configuration of the run in `out` (its run.toml), with the options given again.

    Options that define the run (gait, optimiser, oscillator, population, seed, episodes) must
    agree with it; --generations may differ to extend the run; workers, backend and address are
    free (the result does not depend on them).
    """
    checkpoint = read_checkpoint(out / "checkpoint")  # a missing or corrupt one is named first
    saved = read_run_toml(out) if (out / "run.toml").is_file() else checkpoint["config"]
    fields = {f.name for f in dataclasses.fields(RunConfig)}
    config = RunConfig(**{k: v for k, v in saved.items() if k in fields})
    for key, value in given.items():
        if value is None:
            continue
        if key in RESUME_KEYS and value != getattr(config, key):
            flag = FLAGS.get(key, key)
            raise UsageError(f"--resume: {flag} {value} differs from the run's {getattr(config, key)!r} "
                             f"(in {out / 'run.toml'}); leave it out to continue the run as it was")
        config = dataclasses.replace(config, **{key: value})
    return config


FLAGS = {"gait": "GAIT", "episode_s": "--episode", "validate_s": "--validate", "settle_s": "settle"} | {
    k: f"--{k}" for k in ("optimizer", "oscillator", "population", "seed", "generations", "workers", "backend",
                          "address", "worlds")} | {"start_noise_rad": "--start-noise"}


def differing_setting(out: Path, config: RunConfig) -> str | None:
    """The first setting that defines a run in which the checkpoint in `out` differs from `config`."""
    saved = read_checkpoint(out / "checkpoint")["config"]
    return next((key for key in RESUME_KEYS if saved.get(key) != getattr(config, key)), None)


def resume_view(config: RunConfig) -> dict[str, Any]:
    return {k: getattr(config, k) for k in RESUME_KEYS}
