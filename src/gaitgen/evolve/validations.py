"""Each generation's best on the long validation episode: at once where its training episode goes
on, else several generations' together.

A gait in open loop validates its generation's best by continuing the training episode
(`Evaluator.continues`): a few seconds more of one robot, at once. A closed loop or a run in worlds
runs it again from t = 0, and one robot alone in the batched closed loop is nearly all Python
between its ticks: a walk engine's run spent a fifth of its time on these one-robot episodes. So
those wait (`"validation": None` in the archive and the checkpoint; `best_validated` NaN in the
history) until the run next needs them (its champion pick, the end) and then run as one batch, one
row each: each row's numbers are those it has alone, so the run's files end the same.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from gaitgen.sim.worlds import World

Entry = dict[str, Any]


def validate_best(evaluator, best: int, validate_s: float) -> dict[str, Any] | None:
    """The validation row of candidate `best` of the evaluator's last call, or None: to run later (`settle`)."""
    return evaluator.validate(best, validate_s).row(0) if evaluator.continues(best, validate_s) else None


def pending(archive: list[Entry]) -> bool:
    return any(entry["validation"] is None for entry in archive)


def settle(evaluator, archive: list[Entry], history: list[dict[str, Any]], validate_s: float,
           first_world: Callable[[int], World | None]) -> None:
    """Run every waiting validation in one batch (entry of generation g in `first_world(g)`, its
    generation's first world; None: a run without worlds) and fill in the history's running best."""
    waiting = [entry for entry in archive if entry["validation"] is None]
    if waiting:
        worlds = [first_world(int(entry["generation"])) for entry in waiting]
        metrics = evaluator.validate_again(np.array([entry["genes"] for entry in waiting]),
                                           None if worlds[0] is None else worlds, validate_s)
        for k, entry in enumerate(waiting):
            entry["validation"] = metrics.row(k)
    best = -np.inf
    for entry, row in zip(archive, history):  # one of each a generation, in order
        best = max(best, float(entry["validation"]["fitness"]))
        row["best_validated"] = best
