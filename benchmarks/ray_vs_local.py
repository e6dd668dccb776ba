"""Evaluations per second: the Ray backend against the local backend on the same machine and CPUs.

Both score the same populations of frontal-walk genes in two regimes: random genes (the
start of a run: most candidates fall within a second or two, so the CPG integration and
per-task costs weigh the most) and the same genes with amplitudes cut to 15% (most stand
the whole episode: the physics dominates). The local backend runs one engine on W threads;
the Ray backend a private local Ray with W CPUs, one engine thread per task, for two chunk
sizes (the default, one chunk per CPU, and two chunks per CPU). Rounds are interleaved
(local, Ray chunk A, Ray chunk B, ...) so that load from other processes hits all alike; the
median round counts. Every Ray result is checked equal to the local one.

    python benchmarks/ray_vs_local.py [--workers 2] [--population 22] [--rounds 5] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import secrets
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from gaitgen.gaits import load_gait
from gaitgen.robots import DEFAULT_ROBOT, load
from gaitgen.sim.distributed import CHUNKS_PER_CPU, RayEvaluator
from gaitgen.sim.episode import EpisodeConfig
from gaitgen.sim.evaluate import Evaluator

TARGET_RATIO = 0.85


def evaluations_per_s(evaluator, batches: list[np.ndarray]) -> tuple[float, list]:
    start = time.perf_counter()
    results = [evaluator(genes) for genes in batches]
    return sum(len(g) for g in batches) / (time.perf_counter() - start), results


def quiet(genes: np.ndarray, amplitude: list[int]) -> np.ndarray:
    """The same candidates with small swings: they mostly stand, so each episode runs long."""
    out = genes.copy()
    out[:, amplitude] *= 0.15
    return out


def private_token(folder: Path) -> None:
    """A throwaway auth token for the private cluster (Ray would otherwise write one into ~/.ray)."""
    if "RAY_AUTH_TOKEN_PATH" not in os.environ and "RAY_AUTH_TOKEN" not in os.environ:
        token = folder / "token"
        token.write_text(secrets.token_hex(32))
        os.environ["RAY_AUTH_TOKEN_PATH"] = str(token)


def cpu_model() -> str:
    for line in Path("/proc/cpuinfo").read_text().splitlines() if Path("/proc/cpuinfo").exists() else ():
        if line.startswith("model name"):
            return line.split(":", 1)[1].strip()
    return platform.processor() or platform.machine()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2, help="threads (local) = CPUs (Ray)")
    parser.add_argument("--population", type=int, default=22, help="default: 2 x the frontal gait's 11 genes")
    parser.add_argument("--batches", type=int, default=4, help="populations per round")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--episode", type=float, default=10.0)
    parser.add_argument("--json", action="store_true", help="print only the JSON")
    args = parser.parse_args()

    robot = load(DEFAULT_ROBOT)
    gait = load_gait("frontal", robot)
    config = EpisodeConfig(episode_s=args.episode)
    codec = gait.codec("limit-cycle")
    rng = np.random.default_rng(0)
    random_genes = [rng.random((args.population, len(codec.genes))) for _ in range(args.batches)]
    amplitude = [i for i, name in enumerate(codec.names) if ".amplitude" in name]
    regimes = {"random genes": random_genes, "amplitudes x 0.15": [quiet(g, amplitude) for g in random_genes]}
    default = -(-args.population // (CHUNKS_PER_CPU * args.workers))
    sizes = (default, -(-args.population // (2 * args.workers)))  # the default, and two chunks per CPU

    scratch = tempfile.TemporaryDirectory(prefix="gg-bench-")
    private_token(Path(scratch.name))
    local = Evaluator(robot, gait, "limit-cycle", config, args.workers)
    remote = RayEvaluator(robot, gait, "limit-cycle", config, args.workers)
    backends = ["local", *(f"ray chunk {s}" for s in sizes)]
    rates = {(regime, name): [] for regime in regimes for name in backends}
    try:
        for size in sizes:  # warm-up: worker processes start and build the model
            remote.chunk_size = size
            evaluations_per_s(remote, random_genes[:1])
        for _ in range(args.rounds):
            for regime, batches in regimes.items():
                rate, expected = evaluations_per_s(local, batches)
                rates[regime, "local"].append(rate)
                for size in sizes:
                    remote.chunk_size = size
                    rate, got = evaluations_per_s(remote, batches)
                    rates[regime, f"ray chunk {size}"].append(rate)
                    assert all(np.array_equal(a.fitness, b.fitness) for a, b in zip(got, expected)), size
    finally:
        remote.close()
        local.close()
        scratch.cleanup()

    rows = []
    for (regime, name), values in rates.items():
        rate = statistics.median(values)
        rows.append({"genes": regime, "backend": name, "evaluations_per_s": rate,
                     "ratio_to_local": rate / statistics.median(rates[regime, "local"]),
                     "rounds": [round(v, 2) for v in values]})
    summary = {
        "machine": f"{platform.node()}: {os.cpu_count()} CPUs, {cpu_model()}, "
                   f"load average {os.getloadavg()[0]:.2f}",
        "workers": args.workers, "population": args.population, "episode_s": args.episode,
        "batches_per_round": args.batches, "default_chunk": default, "target_ratio": TARGET_RATIO,
        "results": rows, "identical_metrics": True,
    }
    if not args.json:
        print(f"{summary['machine']}; population {args.population}, {args.episode:g} s episodes, "
              f"{args.workers} CPUs, median of {args.rounds} rounds of {args.batches} populations\n")
        print("| genes | backend | evaluations/s | ratio to local |")
        print("| --- | --- | ---: | ---: |")
        for row in rows:
            print(f"| {row['genes']} | {row['backend']} | {row['evaluations_per_s']:.1f} | "
                  f"{row['ratio_to_local']:.3f} |")
        print()
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
