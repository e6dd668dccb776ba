"""Thesis Figs. 3.5-3.7 / Table 3.6: the frontal walk over several evolution runs.

`--runs` ordinary evolve runs (OUT/runs/runK, seed + k, each resumed from its checkpoint) give
the fitness per generation (Fig. 3.6). The best solution is the run whose best has the highest
validated (long-episode) fitness, since a gait tuned on 10 s can fall just after. For it: its
parameters with their gene ranges (Table 3.6), the servo commands the CPG sends against the
joint angles the simulated servos reach, per oscillated joint (Fig. 3.5), and a filmstrip of
rendered frames over the last FILMSTRIP_PERIODS gait periods of the replay (Fig. 3.7).
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from gaitgen.experiments.base import Experiment
from gaitgen.options import positive, within
from gaitgen.plotting import pyplot, save_png

if TYPE_CHECKING:
    from gaitgen.playback.tracking import Tracking

GAIT = "frontal"
SHOWN_S = 3.0  # joint-tracking plot: the last seconds of the replay
FILMSTRIP_FRAMES = 8
FILMSTRIP_PERIODS = 2


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--runs", type=positive(int, "--runs"), default=10, help="evolution runs (default 10)")
    parser.add_argument("--generations", type=positive(int, "--generations"), default=100,
                        help="generations per run (default 100)")
    parser.add_argument("--population", type=within(int, "--population", 2), help="population (default 2 x genes)")
    parser.add_argument("--optimizer", choices=("cma", "ga"), default="cma", help="cma or ga (default cma)")
    parser.add_argument("--oscillator", choices=("limit-cycle", "sine", "fourier"), default="limit-cycle",
                        help="default limit-cycle")
    parser.add_argument("--episode", type=positive(float, "--episode"), default=10.0, help="episode length, s (default 10)")
    parser.add_argument("--validate", type=positive(float, "--validate"), default=30.0, help="validation episode, s (default 30)")
    parser.add_argument("--seed", type=within(int, "--seed", 0), default=0, help="run k uses seed + k (default 0)")
    parser.add_argument("--workers", type=positive(int, "--workers"), default=None,
                        help="simulation threads (default: all cores)")
    parser.add_argument("--seconds", type=within(float, "--seconds", SHOWN_S), default=10.0,
                        help="replay of the best for the joint plot and filmstrip, s (default 10)")


def run(args: argparse.Namespace, out_dir: Path) -> dict[str, Any]:
    from gaitgen.experiments.oscillator_selection import history_arrays, run_all
    from gaitgen.playback.tracking import track
    from gaitgen.results import read_result

    runs = run_all(args, out_dir / "runs", GAIT, args.oscillator, args.population)
    history = history_arrays(runs)
    best_run = int(np.argmax([r["best_validated_fitness"] for r in runs]))
    result = read_result(Path(runs[best_run]["best"]))
    _write_history(out_dir / "fitness.csv", history)
    _plot_fitness(out_dir / "fitness.png", history, args)
    table = _parameter_table(result)
    _write_parameters(out_dir / "parameters.csv", table)
    _plot_parameters(out_dir / "parameters.png", table, result)
    tracking = track(result, args.seconds)
    _plot_tracking(out_dir / "joints.png", tracking, result)
    _write_tracking(out_dir / "joints.csv", tracking)
    _filmstrip(out_dir / "filmstrip.png", result, tracking)
    validation = result.data["validation"]
    return {
        "gait": GAIT,
        "runs": args.runs,
        "generations": args.generations,
        "final_fitness_mean": float(history["best"].max(axis=1).mean()),
        "final_fitness_std": float(history["best"].max(axis=1).std()),
        "best_run": best_run,
        "best_fitness": result.data["fitness"],
        "best_validated_fitness": validation["fitness"],
        "best_validated_speed_mps": validation["speed_mps"],
        "best_validated_fell": validation["fell"],
        "parameters": {row["name"]: row["value"] for row in table},
        "tracking_rms_rad": {joint: float(np.sqrt(np.nanmean(err**2))) for joint, err in tracking.error().items()},
        "replay_fell": bool(tracking.fell),
    }


def _parameter_table(result) -> list[dict[str, Any]]:
    codec = result.genome.codec
    params = result.data["parameters"]
    rows = [{"name": g.name, "value": float(params[g.name]), "low": g.low, "high": g.high} for g in codec.genes]
    resolved = [  # a follower's offset gene is relative: show the posture it gives too
        {"name": f"{joint}.offset (resolved)", "value": float(result.data["offsets"][joint]), "low": np.nan,
         "high": np.nan}
        for joint in result.gait.offset_follows
    ]
    return rows + resolved


def _write_parameters(path: Path, table: list[dict[str, Any]]) -> None:
    with path.open("w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=["name", "value", "low", "high"])
        writer.writeheader()
        writer.writerows({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()} for row in table)


def _write_history(path: Path, history: dict[str, np.ndarray]) -> None:
    runs, generations = history["best"].shape
    columns = ["generation", "evaluations"] + [f"{c}_run{k}" for c in ("best", "mean") for k in range(runs)]
    data = np.column_stack([np.arange(generations), history["evaluations"][0], history["best"].T, history["mean"].T])
    np.savetxt(path, data, delimiter=",", header=",".join(columns), comments="", fmt="%.6g")


def _write_tracking(path: Path, tracking: Tracking) -> None:
    columns = ["t_s"] + [f"{joint}_{kind}" for joint in tracking.joints for kind in ("command", "angle")]
    series = [s[:, j] for j in range(len(tracking.joints)) for s in (tracking.command, tracking.angle)]
    np.savetxt(path, np.column_stack([tracking.time, *series]), delimiter=",", header=",".join(columns),
               comments="", fmt="%.6g")


def _plot_fitness(path: Path, history: dict[str, np.ndarray], args: argparse.Namespace) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.5))
    generations = np.arange(history["best"].shape[1])
    for values in history["best"]:
        ax.plot(generations, values, color="tab:blue", lw=0.6, alpha=0.4)
    for column, colour in (("best", "tab:blue"), ("mean", "tab:orange")):
        values = history[column]
        centre, spread = values.mean(axis=0), values.std(axis=0)
        ax.plot(generations, centre, color=colour, lw=2, label=f"{column} of the generation (mean over runs)")
        ax.fill_between(generations, centre - spread, centre + spread, color=colour, alpha=0.2)
    ax.set(xlabel="generation", ylabel=f"fitness (m, {args.episode:g} s episode)",
           title=f"{GAIT}: {args.runs} runs, {args.optimizer}, {args.oscillator} (thin: each run's best; band: ± 1 std)")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    save_png(fig, path, dpi=120)


def _plot_parameters(path: Path, table: list[dict[str, Any]], result) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 0.9 + 0.32 * len(table)))
    ax.axis("off")
    cells = [
        [row["name"], f"{row['value']:.4f}", "" if np.isnan(row["low"]) else f"[{row['low']:g}, {row['high']:g}]"]
        for row in table
    ]
    shown = ax.table(cellText=cells, colLabels=["parameter", "value", "gene range"], loc="center", cellLoc="left")
    shown.auto_set_column_width([0, 1, 2])
    shown.scale(1, 1.3)
    validation = result.data["validation"]
    ax.set_title(f"best {GAIT} gait ({result.oscillator}): fitness {result.data['fitness']:.3f}; "
                 f"{validation['episode_s']:g} s validation {validation['speed_mps']:.3f} m/s, "
                 f"fell {validation['fell']}", fontsize=9)
    fig.tight_layout()
    save_png(fig, path, dpi=130)


def _plot_tracking(path: Path, tracking: Tracking, result) -> None:
    from gaitgen.playback.tracking import plot_tracking

    until = "the fall" if tracking.fell else "the end"
    title = f"{result.gait.name}: CPG output against the simulated joint angles ({SHOWN_S:g} s up to {until})"
    save_png(plot_tracking(tracking, title, SHOWN_S), path, dpi=120)


def _filmstrip(path: Path, result, tracking: Tracking) -> None:
    """FILMSTRIP_FRAMES rendered frames over the last gait periods before the end (or the fall),
    each with its time after the settle (the time axis of joints.png)."""
    from gaitgen.sim.render import draw_text, frames, save_image

    end = tracking.last_standing
    dt = tracking.time[1] - tracking.time[0]
    span = int(round(FILMSTRIP_PERIODS * 2 * np.pi * result.tau / dt))
    picks = np.linspace(max(end - span, 0), end, FILMSTRIP_FRAMES).round().astype(int)
    images = [draw_text(image, [(6, 6, f"t = {tracking.time[k]:.2f} s")], size=15)
              for k, image in zip(picks, frames(result.robot, tracking.qpos[picks], width=320, height=400))]
    save_image(np.concatenate(images, axis=1), path)


EXPERIMENT = Experiment(
    name="frontal",
    help="the frontal walk over several runs: fitness, best parameters, joint tracking, filmstrip (thesis Figs. 3.5-3.7)",
    run=run,
    add_arguments=add_arguments,
)
