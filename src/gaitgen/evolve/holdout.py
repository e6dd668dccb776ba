"""The champion of a run in randomised worlds: the generation best that does best in held-out worlds.

A run in worlds scores each generation in its own K worlds, so a generation's best fitness says
as much about how hard its worlds were as about the walk, and the 30 s validation is the nominal
world's alone: picked by that, the champion is the fastest walker on the flat floor, not the
most robust (seed 21 of frontal-robust: the nominal pick survived 164 of the 227 robustness cases,
a generation best beside it 222). So at the end of such a run the `CANDIDATES` generation bests
with the highest training fitness whose validation did not fall are scored together in
`HOLDOUT_WORLDS` worlds drawn once from the run's seed (a stream no generation draws from), with
the gait's own statistic; the best of them is the champion.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from gaitgen.sim.evaluate import gait_worlds

HOLDOUT_WORLDS = 8
CANDIDATES = 30
HOLDOUT_KEY = 2**32 - 1  # the generator's key beside the seed: no run has that many generations


def holdout_worlds(seed: int, gait, episode_s: float) -> tuple:
    """The nominal world and HOLDOUT_WORLDS - 1 drawn from the gait's ranges, the same for every run of the seed."""
    return gait_worlds(gait, episode_s, HOLDOUT_WORLDS, [seed, HOLDOUT_KEY])


def candidates(archive: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The generation bests to compare: the highest training fitness first, those that fell in
    their validation left out (unless all fell)."""
    standing = [a for a in archive if not a["validation"]["fell"]] or archive
    return sorted(standing, key=lambda a: (-a["metrics"]["fitness"], a["generation"]))[:CANDIDATES]


def score_holdout(evaluator, worlds: tuple, archive: list[dict[str, Any]]) -> None:
    """Each candidate's fitness in the held-out worlds, stored in its archive entry as `holdout`."""
    chosen = candidates(archive)
    saved, evaluator.worlds = evaluator.worlds, worlds
    try:
        fitness = evaluator(np.array([a["genes"] for a in chosen])).fitness
    finally:
        evaluator.worlds = saved
    for entry in archive:
        entry.pop("holdout", None)
    for entry, value in zip(chosen, fitness):
        entry["holdout"] = float(value)
