"""The Ray backend: the population split into chunks, one Ray task each, the same engine on every node.

Each Ray worker process builds the robot and an `Evaluator` once (cached per gait, oscillator
and robot in the process) and scores its chunk with one engine thread; Ray runs as many tasks
on a node as it has CPUs, so every core of the cluster is busy. Genes -> metrics is
deterministic per candidate, so concatenating the chunks' metrics in order gives exactly the
numbers of the local backend, whatever the chunking or the cluster.

A worker process (or node) that dies mid-task is replaced and its task run again by Ray
(`max_retries`); only a task that keeps failing stops the run, with one line naming it, and
the run's last checkpoint is intact for `--resume`.
"""

from __future__ import annotations

import dataclasses
import math
import socket
from dataclasses import dataclass
from typing import Any

import numpy as np

from gaitgen.control.timeline import EpisodeConfig
from gaitgen.errors import UsageError
from gaitgen.gaits import Gait, check_kind, parse_gait
from gaitgen.robots import RobotModel, load
from gaitgen.sim.evaluate import Evaluator
from gaitgen.sim.task import Metrics
from gaitgen.sim.trials import SIGMA_RAD

# Tasks per cluster CPU by default. Each task pays a fixed cost (its CPG integration steps
# through every tick, whatever the chunk's size), which outweighed the better balance of 2
# chunks per CPU in benchmarks/ray_vs_local.py on 2 CPUs (ratio to local 0.90-1.08 at 1, 0.67-0.90 at 2).
CHUNKS_PER_CPU = 1
MAX_RETRIES = 3
CONNECT_TIMEOUT_S = 5.0


class ClusterError(UsageError):
    """The cluster lost work that its retries could not recover (the run stops; --resume continues)."""


@dataclass(frozen=True)
class WorkerSpec:
    """What a worker needs to rebuild the evaluator: plain data, so it pickles small and hashes."""

    robot: str
    gait_name: str
    gait_source: str
    oscillator: str


_EVALUATORS: dict[WorkerSpec, Evaluator] = {}  # one per worker process and spec, built on first use


def evaluate_chunk(spec: WorkerSpec, genes: np.ndarray, config: EpisodeConfig,
                   worlds: tuple = ()) -> tuple[Metrics, int]:
    """Score one chunk in a worker process, in the generation's worlds: (metrics, physics steps simulated)."""
    evaluator = _EVALUATORS.get(spec)
    if evaluator is None:
        robot = load(spec.robot)
        gait = parse_gait(spec.gait_source, spec.gait_name, robot)
        evaluator = _EVALUATORS[spec] = Evaluator(robot, gait, spec.oscillator, config, workers=1)
    before = evaluator.steps_simulated
    evaluator.worlds = worlds
    metrics = evaluator(genes, config)
    return metrics, evaluator.steps_simulated - before


def merge(parts: list[Metrics]) -> Metrics:
    """Chunks' metrics, in population order, as one Metrics (the failure reasons stay with their row)."""
    columns: dict[str, Any] = {}
    for field in dataclasses.fields(Metrics):
        values = [getattr(part, field.name) for part in parts]
        columns[field.name] = sum(values, ()) if field.name == "failure" else np.concatenate(values)
    return Metrics(**columns)


def chunks(population: int, chunk_size: int) -> list[slice]:
    return [slice(start, min(start + chunk_size, population)) for start in range(0, population, chunk_size)]


class RayEvaluator:
    """Scores populations on a Ray cluster; same interface and numbers as `Evaluator`.

    address: a running cluster ("HOST:PORT" of its head, "auto", or "ray://HOST:PORT"), whose
    CPUs set the parallelism; None starts a private local Ray with `workers` CPUs (the only
    use of `workers` here), shut down by `close()`.
    chunk_size: candidates per task; None gives about CHUNKS_PER_CPU tasks per cluster CPU.
    """

    def __init__(self, robot: RobotModel, gait: Gait, oscillator: str, config: EpisodeConfig, workers: int,
                 address: str | None = None, chunk_size: int | None = None, max_retries: int = MAX_RETRIES) -> None:
        if chunk_size is not None and chunk_size < 1:
            raise UsageError(f"chunk size must be >= 1, got {chunk_size}")
        check_kind(oscillator)  # an unknown oscillator fails here, not in every worker
        self._ray = _import_ray()
        self._owns_connection = _connect(self._ray, address, workers)
        self.spec = WorkerSpec(_robot_key(robot), gait.name, gait.source, oscillator)
        self.config = config
        self.chunk_size = chunk_size
        self.steps_simulated = 0
        self.worlds: tuple = ()  # set per generation by the run, sent with every task
        self.schedule: tuple = ()  # a walk engine's training commands, set per generation (as `Evaluator.schedule`)
        self._task = self._ray.remote(num_cpus=1, max_retries=max_retries)(evaluate_chunk)
        self._local: Evaluator | None = None  # for the champion's checks (`trials`, `nominal`)

    def close(self) -> None:
        if self._local is not None:
            self._local.close()
        if self._owns_connection and self._ray.is_initialized():
            self._ray.shutdown()
        self._owns_connection = False

    def cluster_cpus(self) -> int:
        return max(1, int(self._ray.cluster_resources().get("CPU", 1)))

    def size_of_chunks(self, population: int) -> int:
        return self.chunk_size or max(1, math.ceil(population / (CHUNKS_PER_CPU * self.cluster_cpus())))

    def __call__(self, genes: np.ndarray, config: EpisodeConfig | None = None) -> Metrics:
        if config is None:
            config = dataclasses.replace(self.config, commands=self.schedule) if self.schedule else self.config
        genes = np.atleast_2d(genes)
        parts = chunks(len(genes), self.size_of_chunks(len(genes)))
        refs = [self._task.remote(self.spec, genes[part], config, self.worlds) for part in parts]
        results = [self._get(ref, part) for ref, part in zip(refs, parts)]
        self.steps_simulated += sum(steps for _, steps in results)
        return merge([metrics for metrics, _ in results])

    def continues(self, index: int, episode_s: float) -> bool:
        """Never: a worker's trajectories stay on its node, so every validation runs from t = 0, many
        at once (`validate_again`; the run asks `validate` only of an evaluator that continues)."""
        return False

    def validate_again(self, genes: np.ndarray, firsts: list | None, episode_s: float) -> Metrics:
        """Candidates (rows, n) from t = 0, row i in `firsts[i]` (None: no worlds), one task a row, all
        submitted before any is awaited (as `Evaluator.validate_again`)."""
        genes, config = np.atleast_2d(genes), dataclasses.replace(self.config, episode_s=episode_s)
        worlds = [()] * len(genes) if firsts is None else [(first,) for first in firsts]
        refs = [self._task.remote(self.spec, genes[k : k + 1], config, worlds[k]) for k in range(len(genes))]
        results = [self._get(ref, slice(k, k + 1)) for k, ref in enumerate(refs)]
        self.steps_simulated += sum(steps for _, steps in results)
        return merge([metrics for metrics, _ in results])

    def trials(self, genes: np.ndarray, episode_s: float, count: int, key: list[int],
               sigma_rad: float = SIGMA_RAD) -> Metrics:
        """A champion's perturbed starts, run here on the head (a few episodes; the numbers of the
        local backend, as every episode is deterministic per candidate)."""
        return self._here().trials(genes, episode_s, count, key, sigma_rad)

    def nominal(self, genes: np.ndarray, episode_s: float) -> Metrics:
        return self._here().nominal(genes, episode_s)

    def stops(self, genes: np.ndarray, walks_s: tuple[float, ...], stand_s: float) -> Metrics:
        return self._here().stops(genes, walks_s, stand_s)

    def _here(self) -> Evaluator:
        if self._local is None:
            robot = load(self.spec.robot)
            gait = parse_gait(self.spec.gait_source, self.spec.gait_name, robot)
            self._local = Evaluator(robot, gait, self.spec.oscillator, self.config, workers=1)
        return self._local

    def _get(self, ref: Any, part: slice) -> tuple[Metrics, int]:
        try:
            return self._ray.get(ref)
        except self._ray.exceptions.RayTaskError as error:  # our code raised in the worker
            raise ClusterError(f"Ray task for candidates {part.start}..{part.stop - 1} failed: "
                               f"{type(error.cause).__name__}: {_first_line(error.cause)}") from None
        except self._ray.exceptions.RayError as error:  # a worker or node lost beyond the retries
            raise ClusterError(f"Ray lost the task for candidates {part.start}..{part.stop - 1} after its "
                               f"retries ({_first_line(error)}); --resume continues from the last generation") from None


def _first_line(error: BaseException) -> str:
    """Ray's messages run over many lines; the CLI prints one."""
    text = str(error).strip()
    return text.splitlines()[0] if text else type(error).__name__


def _robot_key(robot: RobotModel) -> str:
    """The name (or role map path) workers `load` the robot by: they build it again, not from a pickled model."""
    if not robot.key:
        raise UsageError(f"robot {robot.biped.name} was not made by gaitgen.robots.load, so Ray workers cannot build it")
    return robot.key


def _import_ray():
    try:
        import ray
    except ImportError:
        raise UsageError("--backend ray needs Ray: pip install 'gaitgen[ray]'") from None
    return ray


def _connect(ray, address: str | None, workers: int) -> bool:
    """Join the cluster (or start a local one); True when this evaluator owns the connection.

    A host:port that does not answer is refused at once: `ray.init` would wait for it forever.
    """
    if ray.is_initialized():
        return False
    quiet = {"log_to_driver": False, "logging_level": "warning"}
    if address is None:
        ray.init(num_cpus=workers, include_dashboard=False, **quiet)
        return True
    if address != "auto":
        _check_reachable(address)
    try:
        ray.init(address=address, **quiet)
    except (ConnectionError, RuntimeError, ValueError) as error:  # auth errors are ConnectionErrors
        raise UsageError(f"cannot join the Ray cluster at {address}: {_first_line(error)}") from None
    return True


def _check_reachable(address: str) -> None:
    host, _, port = address.removeprefix("ray://").rpartition(":")
    if not host or not port.isdigit():
        raise UsageError(f"--address must be HOST:PORT (the head's `ray start --head --port`), got {address!r}")
    try:
        socket.create_connection((host, int(port)), timeout=CONNECT_TIMEOUT_S).close()
    except OSError as error:
        raise UsageError(f"cannot reach the Ray cluster at {address}: {error.strerror or error}") from None
