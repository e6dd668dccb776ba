"""The champion of a run: the best generation best that is not a knife edge.

Generation bests are ranked (by their score in held-out worlds where the run chose there, then by
their validation fitness) and the first that passes the checks is the champion:

- its validation (30 s on the nominal floor from its generation's start) did not fall, nor do
  the same 30 s from the exact stand keyframe (`nominal`: what a replay of the result shows);
- where the gait sets `max_drift_share` (`[fitness]` or its robot's table), that validation from the
  keyframe strays sideways by at most that share of its distance: a walk that curves off its line
  is not the straight walk asked for, however far it gets;
- where the gait sets `must_stop`, copies of it that walk `STOP_WALKS_S` (four phases of a step)
  and then stop softly (`GaitController.stop`, deploy's soft stop) all stand until
  `STOP_STAND_S` after the longest walk: a walk that cannot stop is no walk to deploy (the T1's
  fastest walks fall forward when they stop);
- it survives `TRIALS` perturbed starts over the validation episode (`sim.trials`: joint angles
  off by 1e-4 rad, one with the solver's warm start kept): a walk that lives on one numerical
  trajectory only is no walk;
- at the end of the run, it also survives `FINAL_TRIALS` more perturbed starts (other draws) and
  walks `LONG_S` seconds without a fall.

Four starts a champion change keep the checks cheap during the run; the twenty at the end are
what the result file reports (and what `gaitgen replay --trials 20` repeats with its own draws).

The checks run lazily, down the ranking until one passes, and their outcome is stored in the
archive entry (and so in the checkpoint): an entry below the champion is never checked, so the
checks cost a few episodes a champion change, not a generation. Each entry's trials are drawn
from (seed, generation), so the champion is a function of the archive alone: the same for a
resumed run, any number of workers and either backend.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from gaitgen.sim.trials import TRIAL_KEY, TRIALS, passed, summary

LONG_S = 120.0  # a champion's last check: this long in the nominal world without a fall
FINAL_TRIALS = 20  # perturbed starts of the final champion
FINAL_KEY = 1  # beside (seed, generation, TRIAL_KEY): the final trials' own draws
STOP_WALKS_S = (6.0, 6.15, 6.3, 6.45)  # a stop check's walks before their soft stops
STOP_STAND_S = 4.0  # and how long after the longest walk each must stand (its stop takes 2 s)

Entry = dict[str, Any]


def ranked(archive: list[Entry]) -> list[Entry]:
    """The generation bests, best first: those scored in held-out worlds by that score, then the
    rest by validation fitness (the earliest of equals first)."""
    scored = sorted((a for a in archive if "holdout" in a), key=lambda a: (-a["holdout"], a["generation"]))
    rest = sorted((a for a in archive if "holdout" not in a),
                  key=lambda a: (-a["validation"]["fitness"], a["generation"]))
    return scored + rest


def checker(evaluator, seed: int, validate_s: float, final: bool, gait=None) -> Callable[[Entry], bool]:
    """The check of an entry (each part run once and stored in it): validation standing, the stops
    (where `gait` asks), trials survived, the exact keyframe's 30 s standing (and straightness, where
    `gait` asks) and, when `final`, more trials and the long episode."""
    share = None if gait is None else gait.max_drift_share
    must_stop = gait is not None and gait.must_stop

    def trials(entry: Entry, name: str, count: int, key: list[int]) -> dict[str, Any]:
        if name not in entry:
            entry[name] = summary(evaluator.trials(np.asarray(entry["genes"]), validate_s, count,
                                                   [seed, entry["generation"], TRIAL_KEY, *key]))
        return entry[name]

    def check(entry: Entry) -> bool:
        if entry["validation"]["fell"] or (must_stop and not stops(evaluator, entry)["stood"]):
            return False
        if not passed(trials(entry, "trials", TRIALS, [])):
            return False
        view = nominal(evaluator, entry, validate_s)
        if view["fell"] or (share is not None and view["drift_m"] > share * max(view["distance_m"], 0.0)):
            return False
        if not final:
            return True
        if not passed(trials(entry, "final_trials", FINAL_TRIALS, [FINAL_KEY])):
            return False
        if "long" not in entry:
            entry["long"] = {**evaluator.nominal(np.asarray(entry["genes"]), LONG_S).row(0), "episode_s": LONG_S}
        return not entry["long"]["fell"]

    return check


def stops(evaluator, entry: Entry) -> dict[str, Any]:
    """The entry's stop check (run once, stored in it): each walk's length, its fall time after the
    stop (None: it stood) and whether all stood."""
    if "stops" not in entry:
        metrics = evaluator.stops(np.asarray(entry["genes"]), STOP_WALKS_S, STOP_STAND_S)
        falls = [row["fall_time_s"] if row["fell"] else None for row in map(metrics.row, range(len(STOP_WALKS_S)))]
        entry["stops"] = {"walks_s": list(STOP_WALKS_S), "stand_s": STOP_STAND_S, "fall_time_s": falls,
                          "stood": all(f is None for f in falls)}
    return entry["stops"]


def nominal(evaluator, entry: Entry, validate_s: float) -> dict[str, Any]:
    """The entry's validation episode from the exact stand keyframe (run once, stored in it): what a
    replay of its result shows, so the result file's validation."""
    if "nominal" not in entry:
        entry["nominal"] = evaluator.nominal(np.asarray(entry["genes"]), validate_s).row(0)
    return entry["nominal"]


def reported_trials(entry: Entry) -> dict[str, Any] | None:
    """The trials a result reports: the final 20 where the entry had them, else the run's 4."""
    return entry.get("final_trials", entry.get("trials"))


def champion(archive: list[Entry], check: Callable[[Entry], bool] | None = None) -> Entry:
    """The first ranked entry that passes `check` (or, if none does, the first ranked: a run's
    files exist from its first generation on; its result file says it failed its checks)."""
    order = ranked(archive)
    return next((entry for entry in order if check is None or check(entry)), order[0])
