"""The thesis' experiments, one module each, registered by name for `gaitgen experiment NAME`.

An experiment writes its plot (PNG) and data (CSV) into an output directory and returns a
JSON-able summary. Add one by writing a module here with a module-level
``EXPERIMENT = Experiment(...)`` and listing the module in ``_MODULES``.
"""

from __future__ import annotations

import argparse
import importlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

_MODULES = ("oscillator", "coupling", "arm_sync", "sprint", "oscillator_selection", "frontal_study")


@dataclass(frozen=True)
class Experiment:
    name: str
    help: str
    run: Callable[[argparse.Namespace, Path], dict[str, Any]]
    add_arguments: Callable[[argparse.ArgumentParser], None] = lambda parser: None


def registry() -> dict[str, Experiment]:
    """All experiments by name (modules are imported lazily so the CLI starts fast)."""
    found: dict[str, Experiment] = {}
    for module in _MODULES:
        try:
            experiment = importlib.import_module(f"{__name__}.{module}").EXPERIMENT
        except ModuleNotFoundError as error:
            if error.name == f"{__name__}.{module}":
                continue  # not written yet
            raise
        found[experiment.name] = experiment
    return found
