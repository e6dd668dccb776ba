"""Thesis Fig. 3.3 / Tables 3.2, 3.3: which oscillator model evolves the better frontal walk?

GA runs of the frontal gait with the limit-cycle, sinusoidal and Fourier oscillators. All models
get the same budget: the same population (default 2 x the limit cycle's genes, the thesis' rule
for its own oscillator) and generations, and run k of every model uses seed + k. Each run is an
ordinary `evolve` run in OUT/runs/MODEL/runK, so a killed experiment picks each run up from its
checkpoint. The final fitness of a run is the best 10 s fitness it found (with the GA's elitism,
the last generation's best); the models are compared pairwise on it with a two-sided
Mann-Whitney U test, which assumes nothing about the fitness distribution.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import itertools
import sys
from pathlib import Path
from typing import Any

import numpy as np

from gaitgen.experiments.base import Experiment
from gaitgen.options import positive, within

GAIT = "frontal"
MODELS = ("limit-cycle", "sine", "fourier")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--runs", type=within(int, "--runs", 2), default=10, help="GA runs per oscillator model (default 10)")
    parser.add_argument("--generations", type=positive(int, "--generations"), default=30, help="generations per run (default 30)")
    parser.add_argument("--population", type=within(int, "--population", 2), help="population of every model (default 2 x the limit cycle's genes)")
    parser.add_argument("--episode", type=positive(float, "--episode"), default=10.0, help="episode length, s (default 10)")
    parser.add_argument("--validate", type=positive(float, "--validate"), default=30.0, help="validation episode of each run's best, s (default 30)")
    parser.add_argument("--optimizer", choices=("ga", "cma"), default="ga", help="ga (the thesis') or cma (default ga)")
    parser.add_argument("--seed", type=within(int, "--seed", 0), default=0, help="run k of each model uses seed + k (default 0)")
    parser.add_argument("--workers", type=positive(int, "--workers"), default=None, help="simulation threads (default: all cores)")


def run(args: argparse.Namespace, out_dir: Path) -> dict[str, Any]:
    population = args.population or 2 * _genes("limit-cycle")
    results = {
        model: run_all(args, out_dir / "runs" / model, GAIT, model, population, label=f"{model} ")
        for model in MODELS
    }
    histories = {model: history_arrays(runs) for model, runs in results.items()}
    final = {model: history["best"].max(axis=1) for model, history in histories.items()}
    tests = _rank_tests(final)
    stats = {model: _stats(values) for model, values in final.items()}
    _write_runs(out_dir / "runs.csv", results, final)
    _write_table(out_dir / "final_fitness.csv", stats, tests, out_dir / "rank_tests.csv")
    _write_generations(out_dir / "generations.csv", histories)
    _plot(out_dir / "oscillator_selection.png", histories, population, args)
    return {
        "gait": GAIT,
        "runs": args.runs,
        "generations": args.generations,
        "population": population,
        "evaluations_per_run": {model: int(runs[0]["evaluations"]) for model, runs in results.items()},
        "final_fitness": stats,
        "validated_speed_mps": {
            model: float(np.mean([r["validation_speed_mps"] for r in runs])) for model, runs in results.items()
        },
        "mann_whitney": tests,
    }


def run_all(args: argparse.Namespace, root: Path, gait: str, model: str, population: int | None,
            label: str = "") -> list[dict[str, Any]]:
    """`args.runs` evolve runs in root/runK (seed + k), each resumed from its checkpoint if it has one.

    Also used by the frontal study. Returns the runs' summaries (as `gaitgen evolve --json`).
    """
    from gaitgen.errors import UsageError
    from gaitgen.evolve.config import RunConfig, differing_setting, resolved_config
    from gaitgen.evolve.run import evolve

    base = RunConfig(gait=gait, optimizer=args.optimizer, oscillator=model, population=population,
                     generations=args.generations, episode_s=args.episode, validate_s=args.validate)
    if args.workers is not None:
        base = dataclasses.replace(base, workers=args.workers)
    if getattr(args, "robot", None):
        from gaitgen.robots import robot_key

        base = dataclasses.replace(base, robot=robot_key(args.robot))
    summaries = []
    for k in range(args.runs):
        out = root / f"run{k}"
        config = dataclasses.replace(base, seed=args.seed + k)
        done = (out / "checkpoint").exists()
        if done:  # an earlier call's run: continued only if it has these settings
            key = differing_setting(out, resolved_config(config))
            if key is not None:
                raise UsageError(f"{out} holds a run with another {key}: choose another --out for these settings")
        summary = evolve(config, out, resume=done)
        best = max(float(row["best"]) for row in _history(Path(summary["out"])))
        walk = (f"fell at {summary['validation_fall_time_s']:.2f} s" if summary["validation_fell"]
                else f"{summary['validation_yaw_rate_rps']:+.3f} rad/s" if summary["turning"]
                else f"{summary['validation_speed_mps']:.3f} m/s")
        print(f"{label}run {k + 1} of {args.runs} (seed {args.seed + k}): best training fitness {best:.3f}; "
              f"best validated gait {walk} over {args.validate:g} s; {summary['wall_s']:.0f} s", file=sys.stderr)
        summaries.append(summary)
    return summaries


def history_arrays(summaries: list[dict[str, Any]]) -> dict[str, np.ndarray]:
    """best, mean and evaluations per generation of each run, (runs, generations), from history.csv."""
    columns: dict[str, list[list[float]]] = {"best": [], "mean": [], "evaluations": []}
    for summary in summaries:
        rows = _history(Path(summary["out"]))
        for name, values in columns.items():
            values.append([float(row[name]) for row in rows])
    return {name: np.array(values) for name, values in columns.items()}


def _history(run: Path) -> list[dict[str, str]]:
    with (run / "history.csv").open() as file:
        return list(csv.DictReader(file))


def _genes(model: str) -> int:
    from gaitgen.gaits import Genome, load_gait

    return Genome.of(load_gait(GAIT), model).size


def _stats(values: np.ndarray) -> dict[str, float]:
    return {
        "mean": float(values.mean()),
        "std": float(values.std(ddof=1)),
        "median": float(np.median(values)),
        "min": float(values.min()),
        "max": float(values.max()),
    }


def _rank_tests(final: dict[str, np.ndarray]) -> dict[str, dict[str, float]]:
    from scipy.stats import mannwhitneyu

    tests = {}
    for first, second in itertools.combinations(final, 2):
        test = mannwhitneyu(final[first], final[second], alternative="two-sided")
        tests[f"{first} vs {second}"] = {"U": float(test.statistic), "p": float(test.pvalue)}
    return tests


def _write_runs(path: Path, results: dict[str, list[dict[str, Any]]], final: dict[str, np.ndarray]) -> None:
    with path.open("w", newline="") as file:
        writer = csv.writer(file)
        writer.writerow(["oscillator", "run", "best_training_fitness", "validated_fitness", "validated_speed_mps",
                         "validated_fell", "evaluations", "wall_s"])
        for model, runs in results.items():
            for k, (summary, fitness) in enumerate(zip(runs, final[model])):
                writer.writerow([model, k, f"{fitness:.6g}", f"{summary['best_validated_fitness']:.6g}",
                                 f"{summary['validation_speed_mps']:.6g}", summary["validation_fell"],
                                 summary["evaluations"], f"{summary['wall_s']:.1f}"])


def _write_table(path: Path, stats: dict[str, dict[str, float]], tests: dict[str, dict[str, float]],
                 tests_path: Path) -> None:
    """Tables 3.2/3.3: the best training fitness per model, and the rank tests (one table a file)."""
    with path.open("w", newline="") as file:
        writer = csv.writer(file)
        writer.writerow(["oscillator", *next(iter(stats.values()))])
        writer.writerows([model, *(f"{v:.6g}" for v in row.values())] for model, row in stats.items())
    with tests_path.open("w", newline="") as file:
        writer = csv.writer(file)
        writer.writerow(["comparison", "U", "p"])
        writer.writerows([pair, f"{test['U']:g}", f"{test['p']:.4g}"] for pair, test in tests.items())


def _write_generations(path: Path, histories: dict[str, dict[str, np.ndarray]]) -> None:
    with path.open("w", newline="") as file:
        writer = csv.writer(file)
        writer.writerow(["oscillator", "generation", "evaluations", "best_mean", "best_std", "mean_mean", "mean_std"])
        for model, history in histories.items():
            for g in range(history["best"].shape[1]):
                best, mean = history["best"][:, g], history["mean"][:, g]
                writer.writerow([model, g, int(history["evaluations"][0, g]), f"{best.mean():.6g}",
                                 f"{best.std(ddof=1):.6g}", f"{mean.mean():.6g}", f"{mean.std(ddof=1):.6g}"])


def _plot(path: Path, histories: dict[str, dict[str, np.ndarray]], population: int, args: argparse.Namespace) -> None:
    from gaitgen.plotting import pyplot, save_png

    plt = pyplot()

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), sharey=True)
    for ax, column, title in zip(axes, ("best", "mean"), ("best fitness of the generation", "mean fitness")):
        for model, history in histories.items():
            values = history[column]
            generations = np.arange(values.shape[1])
            centre, spread = values.mean(axis=0), values.std(axis=0, ddof=1)
            (line,) = ax.plot(generations, centre, lw=1.6, label=model)
            ax.fill_between(generations, centre - spread, centre + spread, color=line.get_color(), alpha=0.2)
        ax.set(xlabel="generation", title=f"{title}: mean over {args.runs} runs ± 1 std")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel(f"fitness (m, {args.episode:g} s episode)")
    axes[0].legend()
    fig.suptitle(f"oscillator selection, {GAIT} gait: {args.optimizer}, population {population}, "
                 f"{args.generations} generations")
    fig.tight_layout()
    save_png(fig, path, dpi=120)


EXPERIMENT = Experiment(
    name="oscillator-selection",
    help="GA runs of the frontal gait with limit-cycle, sine and Fourier oscillators, same budget (thesis Fig. 3.3)",
    run=run,
    add_arguments=add_arguments,
)
