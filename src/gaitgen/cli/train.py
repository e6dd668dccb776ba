"""`gaitgen train`: PPO (stable-baselines3) on the batched environment, for a wall-time budget."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from gaitgen.cli.support import command, emit, print_pairs
from gaitgen.errors import UsageError
from gaitgen.options import positive, within


def cmd_train(args: argparse.Namespace) -> None:
    try:
        import stable_baselines3  # noqa: F401
    except ImportError:
        raise UsageError("gaitgen train needs the rl extra: pip install 'gaitgen[rl]' (torch's CPU build first)") from None
    from gaitgen.envs.batch import Setup, resolve
    from gaitgen.experiments.ppo import train
    from gaitgen.robots import DEFAULT_ROBOT, load, robot_key

    key = robot_key(args.robot) if args.robot else DEFAULT_ROBOT
    setup = Setup(robot=key, gait=args.gait, action=args.action, episode_s=args.episode, worlds=args.worlds,
                  result=args.result, start_noise_rad=args.start_noise, accelerometer=False)
    robot = load(key)
    try:
        resolve(setup, robot)  # a gait, action or result that does not fit: one line, before anything runs
    except ValueError as error:
        raise UsageError(f"gaitgen train: {error}") from None
    name = robot.biped.name
    prefix = "" if name == DEFAULT_ROBOT else f"{name}-"
    out = Path(args.out or f"runs/ppo-{prefix}{Path(args.gait).stem}-{args.action}-s{args.seed}")

    def report(row: dict[str, Any]) -> None:
        mean = f", mean return of the last episodes {row['mean_return']:.3f}" if row["mean_return"] is not None else ""
        print(f"train: {row['wall_s'] / 60:.1f} of {args.budget:g} min, {row['ticks']:,} ticks, "
              f"{row['steps_simulated']:,} physics steps{mean}", file=sys.stderr)

    progress = train(setup, args.seed, 60.0 * args.budget, out, envs=args.envs, marks=args.marks, report=report)
    summary = {"policy": str(out / "policy.json"), "wall_s": progress["wall_s"], "ticks": progress["ticks"],
               "steps_simulated": progress["steps"], "snapshots": len(progress["snapshots"]), "out": str(out)}
    emit(summary, args.json, print_pairs)


def add_commands(sub: argparse._SubParsersAction) -> None:
    parser = command(sub, "train", "train a PPO policy (stable-baselines3) on the simulated robot for a wall-time "
                     "budget: policy.json, a result for replay, robustness and transfer", cmd_train)
    parser.add_argument("gait", nargs="?", default="frontal", help="the task's gait (default frontal; walk: the walk "
                        "engine's command-tracking task)")
    parser.add_argument("--action", choices=("joints", "cpg"), default="cpg",
                        help="joint targets around the stand pose, or modulation of a result's CPG (default cpg)")
    parser.add_argument("--result", help="for --action cpg: the result to modulate (default: the robot's shipped one)")
    parser.add_argument("--budget", type=positive(float, "--budget"), default=10.0, metavar="MINUTES",
                        help="training wall time (default 10); a second call with a larger one continues")
    parser.add_argument("--envs", type=within(int, "--envs", 1), default=64, help="robots at once (default 64)")
    parser.add_argument("--episode", type=positive(float, "--episode"), default=10.0, help="episode, s (default 10)")
    parser.add_argument("--worlds", type=within(int, "--worlds", 1), default=1,
                        help="randomised worlds (default 1: the nominal floor)")
    parser.add_argument("--start-noise", type=within(float, "--start-noise", 0.0, 0.01), default=1e-4, metavar="RAD",
                        help="every episode's joint angles off by N(0, RAD) (default 1e-4, as evolve)")
    parser.add_argument("--seed", type=within(int, "--seed", 0), default=0, help="random seed (default 0)")
    parser.add_argument("--marks", type=within(int, "--marks", 1), default=10,
                        help="snapshots of the policy over the budget (default 10)")
    parser.add_argument("--out", help="run directory (default runs/ppo-GAIT-ACTION-sSEED)")
