"""How a gait evolves from any seed: default `gaitgen evolve GAIT` runs over several seeds.

A figure a user relies on is never the best seed's: this runs the default evolve (the same
settings `gaitgen evolve GAIT --seed S` uses) for --runs seeds from --seed on and tabulates each
run's validated walk (30 s by default): speed along the target, drift as a fraction of the
distance, yaw rate (what a turning gait is scored on) and fall, with their median and minimum
(seeds.csv, and seeds.png: the figure and the drift of each seed, so one bad seed shows at a glance).
Each run is an ordinary evolve run in OUT/runs/runK, so a killed experiment continues each
from its checkpoint.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from gaitgen.evolve.config import RunConfig
from gaitgen.experiments.base import Experiment
from gaitgen.options import positive, within
from gaitgen.storage import write_table

COLUMNS = ("seed", "speed_mps", "distance_m", "drift_m", "drift_fraction", "yaw_rate_rps", "fell", "wall_s")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    defaults = RunConfig()
    parser.add_argument("--gait", default="frontal", help="a shipped gait's name or a gait file (default frontal)")
    parser.add_argument("--runs", type=within(int, "--runs", 1), default=5, help="seeds (default 5)")
    parser.add_argument("--seed", type=within(int, "--seed", 0), default=41,
                        help="run k uses seed + k (default 41: seeds no figure elsewhere uses)")
    parser.add_argument("--generations", type=positive(int, "--generations"), default=defaults.generations,
                        help=f"generations per run (default {defaults.generations}, as evolve)")
    parser.add_argument("--optimizer", choices=("ga", "cma"), default=defaults.optimizer,
                        help=f"ga or cma (default {defaults.optimizer}, as evolve)")
    parser.add_argument("--episode", type=positive(float, "--episode"), default=defaults.episode_s,
                        help=f"training episode, s (default {defaults.episode_s:g})")
    parser.add_argument("--validate", type=positive(float, "--validate"), default=defaults.validate_s,
                        help=f"validation episode of each run's best, s (default {defaults.validate_s:g})")
    parser.add_argument("--workers", type=positive(int, "--workers"), default=None, help="simulation threads (default: all cores)")


def run(args: argparse.Namespace, out_dir: Path) -> dict[str, Any]:
    from gaitgen.experiments.oscillator_selection import run_all
    from gaitgen.gaits import load_gait
    from gaitgen.results import read_json

    gait = load_gait(args.gait)
    summaries = run_all(args, out_dir / "runs", args.gait, "limit-cycle", None, label=f"{gait.name} ")
    rows = []
    for k, summary in enumerate(summaries):
        walk = read_json(Path(summary["best"]))["validation"]
        distance = float(walk["distance_m"])
        rows.append({"seed": args.seed + k, "speed_mps": walk["speed_mps"], "distance_m": distance,
                     "drift_m": walk["drift_m"], "drift_fraction": walk["drift_m"] / max(abs(distance), 1e-9),
                     "yaw_rate_rps": walk["yaw_rate_rps"], "fell": bool(walk["fell"]), "wall_s": summary["wall_s"]})
    write_table(out_dir / "seeds.csv", COLUMNS, rows)
    figure = "yaw_rate_rps" if gait.turn else "speed_mps"
    values = np.array([gait.turn * r[figure] if gait.turn else r[figure] for r in rows])
    _plot(out_dir / "seeds.png", rows, values, f"{gait.name}: {args.optimizer}, {args.generations} generations, "
          f"validated over {args.validate:g} s", "yaw rate the way it turns (rad/s)" if gait.turn else "speed (m/s)")
    return {
        "gait": gait.name,
        "seeds": [r["seed"] for r in rows],
        "figure": figure,
        "median": float(np.median(values)),
        "min": float(values.min()),
        "max_drift_fraction": float(max(r["drift_fraction"] for r in rows)),
        "falls": sum(r["fell"] for r in rows),
        "runs": rows,
    }


def _plot(path: Path, rows: list[dict[str, Any]], values: np.ndarray, title: str, label: str) -> None:
    """Each seed's figure (a fall in red) with the median and minimum, and its drift / distance."""
    from gaitgen.plotting import pyplot, save_png

    plt = pyplot()
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4))
    seeds = [str(r["seed"]) for r in rows]
    colours = ["tab:red" if r["fell"] else "tab:blue" for r in rows]
    left.bar(seeds, values, color=colours)
    left.axhline(float(np.median(values)), color="black", lw=1.2, label=f"median {np.median(values):.3f}")
    left.axhline(float(values.min()), color="grey", ls="--", lw=1, label=f"minimum {values.min():.3f}")
    left.set(xlabel="seed", ylabel=label, title="validated figure (red: fell)")
    left.legend()
    right.bar(seeds, [r["drift_fraction"] for r in rows], color=colours)
    right.set(xlabel="seed", ylabel="drift / distance", title="drift as a fraction of the distance")
    for ax in (left, right):
        ax.grid(alpha=0.3, axis="y")
    fig.suptitle(title)
    fig.tight_layout()
    save_png(fig, path, dpi=120)


EXPERIMENT = Experiment(
    "seeds",
    "default `evolve GAIT` over several seeds: validated speed, drift, yaw rate, fall; median and minimum "
    "(seeds.png, seeds.csv)",
    run,
    add_arguments,
)
