"""Does a gait evolved at the 5 ms step walk the same at finer steps? (It should, or the
optimiser found an integration artefact rather than a walk.)

Each setting recompiles the result's robot with that step and integrator and replays the
result's genes over its own settle and `--seconds` (the evaluation engine, one candidate).

    python benchmarks/transfer.py [RESULT.json] [--seconds 30] [--quick]
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from gaitgen.results import Result, read_result
from gaitgen.robots.model import compile_robot
from gaitgen.sim.evaluate import Evaluator

SETTINGS = ((0.005, "implicitfast"), (0.0025, "implicitfast"), (0.002, "implicitfast"), (0.001, "implicitfast"),
            (0.001, "rk4"))
QUICK_SECONDS = 3.0  # every setting, a few strides each: a smoke run in seconds
DEFAULT_RESULT = Path(__file__).parents[1] / "tests" / "data" / "frontal-walk.json"
HEADER = ("| step (ms) | integrator | speed (m/s) | drift (m) | heading change (rad) | fell |\n"
          "|---|---|---|---|---|---|")


def replay_at(result: Result, step: float, integrator: str, seconds: float) -> dict:
    """The result's metrics (one row) with its robot compiled at `step` and `integrator`."""
    biped = result.robot.biped
    robot = compile_robot(biped, dataclasses.replace(biped.physics, timestep=step, integrator=integrator))
    evaluator = Evaluator(robot, result.gait, result.oscillator, result.episode(seconds), 1)
    try:
        return evaluator(result.genes[None]).row(0)
    finally:
        evaluator.close()


def table_row(step: float, integrator: str, m: dict) -> str:
    fell = f"at {m['fall_time_s']:.1f} s" if m["fell"] else "no"
    return (f"| {step * 1e3:g} | {integrator} | {m['speed_mps']:.3f} | {m['drift_m']:.3f} | "
            f"{m['heading_change_rad']:+.3f} | {fell} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("result", nargs="?", default=str(DEFAULT_RESULT), help="a best.json or a shipped result's name")
    parser.add_argument("--seconds", type=float, default=None, help=f"default 30 ({QUICK_SECONDS:g} with --quick)")
    parser.add_argument("--quick", action="store_true", help=f"{QUICK_SECONDS:g} s episodes (a smoke run)")
    args = parser.parse_args()
    seconds = args.seconds if args.seconds is not None else (QUICK_SECONDS if args.quick else 30.0)
    result = read_result(args.result)
    print(HEADER)
    for step, integrator in SETTINGS:
        print(table_row(step, integrator, replay_at(result, step, integrator, seconds)), flush=True)


if __name__ == "__main__":
    main()
