"""A closed loop's generation in randomised worlds: all worlds in one batch against a batch a model structure.

`sim.in_worlds.simulate` runs a closed loop's worlds as one batch, the rows of each model structure
(a bump field adds geoms) next to each other, so the loop's Python (the CPG, the readings, the
recorder) runs once a tick for all of them; before, each structure was its own batch run after the
other. Both are timed here in the same process, round after round, on one generation of a gait
evolved in worlds (its champion's genes with a little noise, so the candidates walk the whole
episode), and their trajectories are checked to be the same bit for bit.

    python benchmarks/worlds_batch.py [--gait frontal-robust] [--rounds 5] [--json]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import platform
import time
from pathlib import Path

import numpy as np

from gaitgen.control.timeline import EpisodeConfig
from gaitgen.gaits import load_gait
from gaitgen.results import read_result
from gaitgen.sim.evaluate import Evaluator, gait_worlds
from gaitgen.sim.in_worlds import simulate
from gaitgen.sim.threads import structure as structure_of

HERE = Path(__file__).parent
GAITS = {"frontal-robust": ("frontal-robust", "frontal-robust", 10.0),  # (result, gait file, episode s)
         "walk-worlds": ("walk", str(HERE / "walk-worlds.toml"), 16.0)}


def measure(name: str, population: int, rounds: int) -> dict:
    result_name, gait_file, episode_s = GAITS[name]
    result = read_result(result_name)
    robot = result.robot
    gait = load_gait(gait_file, robot)
    evaluator = Evaluator(robot, gait, "limit-cycle", EpisodeConfig(episode_s=episode_s), workers=2)
    config = evaluator.config
    if gait.command is not None:
        config = dataclasses.replace(config, commands=gait.command.schedule(config.settle_s + episode_s,
                                                                            np.random.default_rng([0, 1])))
    worlds = gait_worlds(gait, episode_s, gait.worlds, [0, 1])
    noise = np.random.default_rng(0).normal(0.0, 0.02, (population, len(result.genes)))
    genes = np.clip(np.asarray(result.genes) + noise, 0.0, 1.0)
    k = len(worlds)
    rows_worlds = [world for _ in range(population) for world in worlds]
    candidate = np.repeat(np.arange(population), k)
    per_world = np.array([structure_of(world.model(robot, sensors=True)) for world in worlds])
    structure = per_world[np.arange(population * k) % k]  # row i: candidate i // k in world i % k

    def together():
        return simulate(robot, rows_worlds, config, evaluator.task, workers=2,
                        controllers=lambda rows: evaluator.controller(genes[candidate[rows]], config))

    def one_a_structure():
        torso = np.empty((population * k, *together_traj.torso.shape[1:]))
        steps = 0
        for key in np.unique(structure):
            rows = np.flatnonzero(structure == key)
            def controllers(sub, rows=rows):
                return evaluator.controller(genes[candidate[rows[sub]]], config)

            part = simulate(robot, [rows_worlds[r] for r in rows], config, evaluator.task, workers=2,
                            controllers=controllers)
            torso[rows], steps = part.torso, steps + part.steps_simulated
        return torso, steps

    together_traj = together()
    times: dict[str, list[float]] = {"together": [], "one_a_structure": []}
    try:
        for _ in range(rounds):
            start = time.perf_counter()
            traj = together()
            times["together"].append(time.perf_counter() - start)
            start = time.perf_counter()
            torso, steps = one_a_structure()
            times["one_a_structure"].append(time.perf_counter() - start)
            if not (np.array_equal(torso, traj.torso, equal_nan=True) and steps == traj.steps_simulated):
                raise SystemExit("the two batchings gave different trajectories")
    finally:
        evaluator.close()
    ratios = np.array(times["one_a_structure"]) / np.array(times["together"])
    return {"gait": name, "worlds": k, "structures": int(np.unique(structure).size), "population": population,
            "episode_s": episode_s, "rounds": rounds, "together_s": float(np.median(times["together"])),
            "one_a_structure_s": float(np.median(times["one_a_structure"])),
            "speedup": float(np.median(ratios)), "speedup_min": float(ratios.min()), "speedup_max": float(ratios.max()),
            "fell": int((traj.fall_step >= 0).sum())}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--gait", choices=sorted(GAITS), action="append",
                        help="this gait only (repeatable; default both)")
    parser.add_argument("--population", type=int, default=24, help="candidates a generation (default 24)")
    parser.add_argument("--rounds", type=int, default=5, help="alternating rounds, a median over them (default 5)")
    parser.add_argument("--json", action="store_true", help="one JSON line")
    args = parser.parse_args()
    for name in ("population", "rounds"):
        if getattr(args, name) < 1:
            parser.error(f"--{name} must be >= 1, got {getattr(args, name)}")
    rows = [measure(name, args.population, args.rounds) for name in args.gait or sorted(GAITS)]
    out = {"machine": f"{platform.processor() or platform.machine()}, {platform.python_version()}", "runs": rows}
    print(json.dumps(out, indent=None if args.json else 2))


if __name__ == "__main__":
    main()
