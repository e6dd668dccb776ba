"""Does a gait evolved at the 5 ms step walk the same at finer steps? (It should, or the
optimiser found an integration artefact rather than a walk.)

    python benchmarks/transfer.py [RESULT.json] [--seconds 30]
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from gaitgen.robots import DEFAULT_ROBOT, ROBOTS
from gaitgen.robots.model import compile_robot
from gaitgen.sim.episode import EpisodeConfig
from gaitgen.sim.evaluate import Evaluator
from gaitgen.sim.replay import load_result

SETTINGS = ((0.005, "implicitfast"), (0.0025, "implicitfast"), (0.002, "implicitfast"), (0.001, "implicitfast"), (0.001, "rk4"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("result", nargs="?", default=str(Path(__file__).parents[1] / "tests" / "data" / "frontal-walk.json"))
    parser.add_argument("--seconds", type=float, default=30.0)
    args = parser.parse_args()
    result = load_result(Path(args.result))
    biped = ROBOTS[DEFAULT_ROBOT]
    print("| step (ms) | integrator | speed (m/s) | drift (m) | heading change (rad) | fell |")
    print("|---|---|---|---|---|---|")
    for step, integrator in SETTINGS:
        robot = compile_robot(biped, dataclasses.replace(biped.physics, timestep=step, integrator=integrator))
        evaluator = Evaluator(robot, result.gait, result.oscillator, EpisodeConfig(episode_s=args.seconds), 1)
        try:
            m = evaluator(result.genes[None]).row(0)
        finally:
            evaluator.close()
        print(f"| {step * 1e3:g} | {integrator} | {m['speed_mps']:.3f} | {m['drift_m']:.3f} | "
              f"{m['heading_change_rad']:+.3f} | {'at %.1f s' % m['fall_time_s'] if m['fell'] else 'no'} |")


if __name__ == "__main__":
    main()
