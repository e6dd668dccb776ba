"""Perturbed starts ("trials"): the check that a walk is not a knife edge.

A walk can survive the exact stand keyframe on MuJoCo's exact solver path and fall when either
moves by a hair: such a champion falls on the next MuJoCo release, in another engine and on the
robot. A trial is one episode from the stand pose with every joint angle off by N(0, sigma)
(a draw of its own); the last trial of a set also keeps the solver's warm start from step to
step, as a plain MuJoCo loop does, where the engine starts it cold at every chunk. A walk passes
when it falls in none; what it did is summarised by the median and the minimum over the trials.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np

from gaitgen.sim.state import Start
from gaitgen.sim.task import Metrics
from gaitgen.sim.worlds import World

TRIALS = 4  # perturbed starts a champion must survive (over the validation episode)
SIGMA_RAD = 1e-4  # the joint-angle noise of a trial: far below any servo's resolution
TRIAL_KEY = 2**32 - 2  # the generator's key beside a run's seed and generation: no other stream uses it


def trial_worlds(count: int, key: Sequence[int], sigma_rad: float = SIGMA_RAD, warm_last: bool = True,
                 base: World = World()) -> tuple[World, ...]:
    """`count` perturbed starts in `base`'s world, start k drawn with key (*key, k); the last one also
    keeps the solver's warm start (if `warm_last`)."""
    return tuple(dataclasses.replace(base, start=Start(sigma_rad, (*map(int, key), k)),
                                     warm_start=warm_last and k == count - 1) for k in range(count))


def summary(metrics: Metrics, sigma_rad: float = SIGMA_RAD) -> dict[str, Any]:
    """What a set of trials did, as plain JSON: how many survived, and the median and minimum of the
    speed, yaw rate and fitness over them (the yaw rate's minimum is the one nearest zero)."""
    fell = np.asarray(metrics.fell) | np.array([f is not None for f in metrics.failure])
    yaw = np.asarray(metrics.yaw_rate_rps)
    falls = np.asarray(metrics.fall_time_s)[fell & np.isfinite(metrics.fall_time_s)]
    return {
        "trials": int(fell.size),
        "survived": int((~fell).sum()),
        "sigma_rad": sigma_rad,
        "speed_median_mps": float(np.median(metrics.speed_mps)),
        "speed_min_mps": float(np.min(metrics.speed_mps)),
        "yaw_rate_median_rps": float(np.median(yaw)),
        "yaw_rate_min_rps": float(yaw[np.argmin(np.abs(yaw))]),
        "fitness_median": float(np.median(metrics.fitness)),
        "fitness_min": float(np.min(metrics.fitness)),
        "first_fall_s": float(falls.min()) if falls.size else None,
    }


def passed(trials: dict[str, Any]) -> bool:
    return trials["survived"] == trials["trials"]
