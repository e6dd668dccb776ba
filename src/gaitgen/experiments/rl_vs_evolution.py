"""Evolution against reinforcement learning on one task, one machine and one wall-time budget.

Three learners walk the same Task (the gait's fitness: distance along the target less drift and
turning, times the share of the episode standing; 10 s episodes from the stand pose, joint
angles off by N(0, 1e-4 rad)) for `--budget` minutes each on the same cores, `--runs` seeds each:

- `cma`: `gaitgen evolve GAIT` (CMA-ES over the CPG's genes, from scratch) stopped at the budget;
- `ppo-joints`: PPO (stable-baselines3) on `gaitgen/Walk-v0`'s joint targets, from scratch;
- `ppo-cpg`: PPO modulating the gait's shipped CPG (`gaitgen/WalkCPG-v0`, CPG-RL style): it
  starts from an evolved walk, whose evolution is not charged to its budget.

Neither side's yardstick eats its budget: each saves what it has at `--marks` points of its
training wall time (CMA-ES its champion so far, PPO a snapshot of its policy), and afterwards
each is replayed over `--validate` s from the exact stand keyframe by `playback.replay` (the
policy through its `Controller` in the closed loop), scored by the same Task. A curve is the best
walking speed without a fall reached by then, against wall time and against simulated physics
steps. The runs live in OUT/METHOD/sSEED; a killed experiment continues each where it stopped.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path
from typing import Any

import numpy as np

from gaitgen.experiments.base import Experiment
from gaitgen.options import positive, within
from gaitgen.storage import write_table

METHODS = ("cma", "ppo-joints", "ppo-cpg")
COLUMNS = ("method", "seed", "mark", "wall_s", "steps_simulated", "speed_mps", "fell", "best_speed_mps",
           "trials_survived")
TRIALS = 4  # perturbed starts (joint angles + N(0, 1e-4 rad)) each run's best walk is run from


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--gait", default="frontal", help="a shipped gait with a shipped result (default frontal)")
    parser.add_argument("--budget", type=positive(float, "--budget"), default=15.0, metavar="MINUTES",
                        help="training wall time of each run (default 15)")
    parser.add_argument("--runs", type=within(int, "--runs", 1), default=3, help="seeds a method (default 3)")
    parser.add_argument("--seed", type=within(int, "--seed", 0), default=41, help="run k uses seed + k (default 41)")
    parser.add_argument("--methods", default=",".join(METHODS), help=f"comma-separated of {', '.join(METHODS)}")
    parser.add_argument("--marks", type=within(int, "--marks", 1), default=15,
                        help="points of each run's budget where its walk is kept and later replayed (default 15)")
    parser.add_argument("--envs", type=within(int, "--envs", 1), default=64, help="PPO's robots at once (default 64)")
    parser.add_argument("--validate", type=positive(float, "--validate"), default=30.0,
                        help="replay of each kept walk, s (default 30)")


def methods_of(text: str) -> list[str]:
    from gaitgen.errors import UsageError

    chosen = [m.strip() for m in text.split(",") if m.strip()]
    unknown = [m for m in chosen if m not in METHODS]
    if unknown or not chosen:
        raise UsageError(f"--methods: unknown {', '.join(unknown) or 'none given'} (known: {', '.join(METHODS)})")
    return chosen


def run(args: argparse.Namespace, out_dir: Path) -> dict[str, Any]:
    methods, budget_s = methods_of(args.methods), 60.0 * args.budget
    rows: list[dict[str, Any]] = []
    for k in range(args.runs):  # seed by seed, so a change in the machine's load falls on every method alike
        for method in methods:
            seed, out = args.seed + k, out_dir / method / f"s{args.seed + k}"
            print(f"{method} seed {seed}: training {args.budget:g} min", file=sys.stderr)
            marks = _cma(args, seed, budget_s, out) if method == "cma" else _ppo(args, method, seed, budget_s, out)
            rows += _scored(method, seed, marks, args.validate)
            print(f"{method} seed {seed}: best {rows[-1]['best_speed_mps']:.3f} m/s without a fall over "
                  f"{args.validate:g} s", file=sys.stderr)
    write_table(out_dir / "curves.csv", COLUMNS, rows)
    table = _table(rows, methods)
    _plot(out_dir / "rl_vs_evolution.png", rows, methods, args)
    return {"gait": args.gait, "budget_min": args.budget, "seeds": [args.seed + k for k in range(args.runs)],
            "validate_s": args.validate, "methods": table, "curves": str(out_dir / "curves.csv")}


def _cma(args: argparse.Namespace, seed: int, budget_s: float, out: Path) -> list[dict[str, Any]]:
    """The evolve run on the budget; at each mark the champion so far (best validated), as genes."""
    from gaitgen.evolve.config import RunConfig
    from gaitgen.evolve.files import read_checkpoint
    from gaitgen.evolve.run import evolve

    config = RunConfig(gait=args.gait, robot=_robot(args), optimizer="cma", seed=seed, generations=10_000,
                       budget_s=budget_s)
    evolve(config, out, resume=(out / "checkpoint").exists())
    state = read_checkpoint(out / "checkpoint")
    history, archive = state["history"], state["archive"]
    marks = []
    for mark in range(1, args.marks + 1):
        upto = [i for i, h in enumerate(history) if h["wall_s"] <= mark * budget_s / args.marks]
        if not upto:
            continue
        best = max(upto, key=lambda i: archive[i]["validation"]["fitness"])
        marks.append({"mark": mark, "wall_s": history[upto[-1]]["wall_s"],
                      "steps_simulated": history[upto[-1]]["steps_simulated"], "genes": archive[best]["genes"],
                      "out": out})
    return marks


def _ppo(args: argparse.Namespace, method: str, seed: int, budget_s: float, out: Path) -> list[dict[str, Any]]:
    from gaitgen.envs.batch import Setup
    from gaitgen.experiments.ppo import train

    setup = Setup(robot=_robot(args), gait=args.gait, action=method.removeprefix("ppo-"), start_noise_rad=1e-4,
                  accelerometer=False)
    progress = train(setup, seed, budget_s, out, envs=args.envs, marks=args.marks)
    return [{**snap, "policy": out / snap["file"]} for snap in progress["snapshots"]]


def _robot(args: argparse.Namespace) -> str:
    """The robot both sides train on: `--robot` (the Nao by default)."""
    from gaitgen.robots import DEFAULT_ROBOT, robot_key

    return robot_key(args.robot) if getattr(args, "robot", None) else DEFAULT_ROBOT


def _scored(method: str, seed: int, marks: list[dict[str, Any]], seconds: float) -> list[dict[str, Any]]:
    """Each mark's walk replayed over `seconds` from the keyframe; the best speed without a fall so far.
    The best walk is run again from `TRIALS` perturbed starts (no knife edges): its last row says how many
    it survived."""
    from gaitgen.envs.policy import read_policy
    from gaitgen.playback.replay import replay, replay_trials
    from gaitgen.results import read_result

    rows, best, best_walk = [], 0.0, None
    evolved = read_result(marks[0]["out"] / "best.json") if marks and "genes" in marks[0] else None
    for mark in marks:
        walk = read_policy(mark["policy"]) if evolved is None else \
            dataclasses.replace(evolved, genes=np.asarray(mark["genes"]))  # the champion at that mark
        metrics = replay(walk, seconds)[0].row(0)
        fell = bool(metrics["fell"] or metrics["failure"] is not None)
        if not fell and float(metrics["speed_mps"]) > best:
            best, best_walk = float(metrics["speed_mps"]), walk
        rows.append({"method": method, "seed": seed, "mark": mark["mark"], "wall_s": float(mark["wall_s"]),
                     "steps_simulated": int(mark["steps_simulated"]), "speed_mps": float(metrics["speed_mps"]),
                     "fell": fell, "best_speed_mps": best, "trials_survived": ""})
    if rows:
        rows[-1]["trials_survived"] = replay_trials(best_walk, seconds, TRIALS, 1)["survived"] if best_walk else 0
    return rows


def _table(rows: list[dict[str, Any]], methods: list[str]) -> dict[str, Any]:
    """Per method, over its seeds: the final best speed's median and minimum, steps and wall time."""
    table = {}
    for method in methods:
        finals = [max((r for r in rows if r["method"] == method and r["seed"] == s), key=lambda r: r["mark"])
                  for s in sorted({r["seed"] for r in rows if r["method"] == method})]
        speeds = np.array([r["best_speed_mps"] for r in finals])
        table[method] = {"best_speed_median_mps": float(np.median(speeds)), "best_speed_min_mps": float(speeds.min()),
                         "best_walk_trials_survived": [int(r["trials_survived"]) for r in finals],
                         "trials": TRIALS,
                         "steps_median": float(np.median([r["steps_simulated"] for r in finals])),
                         "wall_median_s": float(np.median([r["wall_s"] for r in finals])),
                         "per_seed_mps": [float(v) for v in speeds]}
    return table


def _plot(path: Path, rows: list[dict[str, Any]], methods: list[str], args: argparse.Namespace) -> None:
    from gaitgen.plotting import pyplot, save_png

    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    colors = dict(zip(METHODS, ("tab:blue", "tab:red", "tab:orange")))
    for method in methods:
        for n, seed in enumerate(sorted({r["seed"] for r in rows if r["method"] == method})):
            run_rows = sorted((r for r in rows if r["method"] == method and r["seed"] == seed), key=lambda r: r["mark"])
            best = [r["best_speed_mps"] for r in run_rows]
            label = method if n == 0 else None
            axes[0].step([r["wall_s"] / 60 for r in run_rows], best, where="post", color=colors[method], label=label)
            axes[1].step([r["steps_simulated"] for r in run_rows], best, where="post", color=colors[method])
    axes[0].set_xlabel("training wall time (min)")
    axes[1].set_xlabel("simulated physics steps")
    axes[1].set_xscale("log")
    axes[0].set_ylabel(f"best speed without a fall over {args.validate:g} s (m/s)")
    axes[0].legend()
    fig.suptitle(f"{args.gait}: CMA-ES (CPG) against PPO, {args.budget:g} min a run on the same machine, one line a seed")
    fig.tight_layout()
    save_png(fig, path)


EXPERIMENT = Experiment("rl-vs-evolution", "CMA-ES on the CPG against PPO (joints, CPG modulation) on one task and "
                        "wall-time budget: best walking speed against wall time and simulated steps",
                        run, add_arguments)
