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
    python benchmarks/ray_vs_local.py --quick    # a smoke run: small populations, short episodes, one round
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
from typing import Any, Protocol

import numpy as np

from gaitgen.control.timeline import EpisodeConfig
from gaitgen.gaits import Genome, load_gait
from gaitgen.robots import DEFAULT_ROBOT, load
from gaitgen.sim.distributed import CHUNKS_PER_CPU, RayEvaluator
from gaitgen.sim.evaluate import Evaluator
from gaitgen.sim.task import Metrics

TARGET_RATIO = 0.85
OSCILLATOR = "limit-cycle"
QUICK = {"population": 4, "batches": 1, "rounds": 1, "episode": 1.0}  # --quick: seconds, not minutes
Rates = dict[tuple[str, str], list[float]]


class Backend(Protocol):
    def __call__(self, genes: np.ndarray) -> Metrics: ...


def evaluations_per_s(evaluator: Backend, batches: list[np.ndarray]) -> tuple[float, list[Metrics]]:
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


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2, help="threads (local) = CPUs (Ray)")
    parser.add_argument("--population", type=int, default=22, help="default: 2 x the frontal gait's 11 genes")
    parser.add_argument("--batches", type=int, default=4, help="populations per round")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--episode", type=float, default=10.0)
    parser.add_argument("--quick", action="store_true",
                        help="a smoke run: " + ", ".join(f"{k} {v:g}" for k, v in QUICK.items()))
    parser.add_argument("--json", action="store_true", help="print only the JSON")
    args = parser.parse_args()
    if args.quick:
        vars(args).update(QUICK)
    return args


def regimes(genome: Genome, population: int, batches: int) -> dict[str, list[np.ndarray]]:
    """The two gene regimes, the same random candidates in both (seeded: every run scores the same)."""
    rng = np.random.default_rng(0)
    random_genes = [rng.random((population, genome.size)) for _ in range(batches)]
    amplitude = [i for i, name in enumerate(genome.codec.names) if ".amplitude" in name]
    return {"random genes": random_genes, "amplitudes x 0.15": [quiet(g, amplitude) for g in random_genes]}


def chunk_sizes(population: int, workers: int) -> tuple[int, int]:
    """Ray's default chunk (CHUNKS_PER_CPU per CPU), and two chunks per CPU."""
    return -(-population // (CHUNKS_PER_CPU * workers)), -(-population // (2 * workers))


def interleaved(local: Evaluator, remote: RayEvaluator, gene_sets: dict[str, list[np.ndarray]],
                sizes: tuple[int, ...], rounds: int) -> Rates:
    """Every backend's rate per round, rounds interleaved so that outside load hits all alike;
    every Ray result checked equal to the local one."""
    rates: Rates = {(regime, name): [] for regime in gene_sets for name in backend_names(sizes)}
    for size in sizes:  # warm-up: worker processes start and build the model
        remote.chunk_size = size
        evaluations_per_s(remote, next(iter(gene_sets.values()))[:1])
    for _ in range(rounds):
        for regime, batches in gene_sets.items():
            rate, expected = evaluations_per_s(local, batches)
            rates[regime, "local"].append(rate)
            for size in sizes:
                remote.chunk_size = size
                rate, got = evaluations_per_s(remote, batches)
                rates[regime, f"ray chunk {size}"].append(rate)
                assert all(np.array_equal(a.fitness, b.fitness) for a, b in zip(got, expected)), size
    return rates


def backend_names(sizes: tuple[int, ...]) -> list[str]:
    return ["local", *(f"ray chunk {s}" for s in sizes)]


def measure(args: argparse.Namespace, sizes: tuple[int, ...]) -> Rates:
    """Both backends on the frontal gait, the Ray one a private local cluster with a throwaway token."""
    robot = load(DEFAULT_ROBOT)
    gait = load_gait("frontal", robot)
    config = EpisodeConfig(episode_s=args.episode)
    gene_sets = regimes(Genome.of(gait, OSCILLATOR), args.population, args.batches)
    with tempfile.TemporaryDirectory(prefix="gg-bench-") as scratch:
        private_token(Path(scratch))
        local = Evaluator(robot, gait, OSCILLATOR, config, args.workers)
        try:
            remote = RayEvaluator(robot, gait, OSCILLATOR, config, args.workers)
            try:
                return interleaved(local, remote, gene_sets, sizes, args.rounds)
            finally:
                remote.close()
        finally:
            local.close()


def summarise(args: argparse.Namespace, sizes: tuple[int, ...], rates: Rates) -> dict[str, Any]:
    rows = []
    for (regime, name), values in rates.items():
        rate = statistics.median(values)
        rows.append({"genes": regime, "backend": name, "evaluations_per_s": rate,
                     "ratio_to_local": rate / statistics.median(rates[regime, "local"]),
                     "rounds": [round(v, 2) for v in values]})
    return {
        "machine": f"{platform.node()}: {os.cpu_count()} CPUs, {cpu_model()}, "
                   f"load average {os.getloadavg()[0]:.2f}",
        "workers": args.workers, "population": args.population, "episode_s": args.episode,
        "batches_per_round": args.batches, "default_chunk": sizes[0], "target_ratio": TARGET_RATIO,
        "results": rows, "identical_metrics": True,
    }


def print_table(args: argparse.Namespace, summary: dict[str, Any]) -> None:
    print(f"{summary['machine']}; population {args.population}, {args.episode:g} s episodes, "
          f"{args.workers} CPUs, median of {args.rounds} rounds of {args.batches} populations\n")
    print("| genes | backend | evaluations/s | ratio to local |")
    print("| --- | --- | ---: | ---: |")
    for row in summary["results"]:
        print(f"| {row['genes']} | {row['backend']} | {row['evaluations_per_s']:.1f} | "
              f"{row['ratio_to_local']:.3f} |")
    print()


def main() -> None:
    args = parse_args()
    sizes = chunk_sizes(args.population, args.workers)
    summary = summarise(args, sizes, measure(args, sizes))
    if not args.json:
        print_table(args, summary)
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
