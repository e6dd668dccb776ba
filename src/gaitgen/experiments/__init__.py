"""The thesis' experiments, one module each, listed here for `gaitgen experiment NAME`.

Add one by writing a module with a module-level ``EXPERIMENT = Experiment(...)`` and adding it
to ``EXPERIMENTS``. Each module imports its heavy dependencies inside `run`, so listing them
costs the CLI's start-up nothing.
"""

from __future__ import annotations

from gaitgen.experiments import (
    arm_sync,
    coupling,
    course,
    frontal_study,
    oscillator,
    oscillator_selection,
    rl_vs_evolution,
    seeds,
    sprint,
)
from gaitgen.experiments.base import Experiment

EXPERIMENTS: tuple[Experiment, ...] = tuple(
    module.EXPERIMENT for module in (oscillator, coupling, arm_sync, sprint, oscillator_selection, frontal_study,
                                      seeds, course, rl_vs_evolution)
)


def registry() -> dict[str, Experiment]:
    """All experiments by name."""
    return {experiment.name: experiment for experiment in EXPERIMENTS}
