"""The Ray backend on a real local cluster: same numbers as the local backend, survives a killed worker.

The cluster is a `ray start --head --block` started by the fixture in its own session, on
127.0.0.1 with 2 CPUs, its own temp dir and its own auth token; the finalizer ends that
session's processes by id (not `ray stop --force`, which would end every Ray on the machine).
"""

from __future__ import annotations

import dataclasses
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("ray", reason="the Ray backend needs `pip install gaitgen[ray]`")

from gaitgen.cli import main
from gaitgen.control.timeline import EpisodeConfig
from gaitgen.errors import UsageError
from gaitgen.evolve.run import RunConfig, evolve
from gaitgen.gaits import Genome, load_gait
from gaitgen.sim.distributed import RayEvaluator, chunks, merge
from gaitgen.sim.evaluate import Evaluator
from gaitgen.sim.task import Metrics

TINY = ["--optimizer", "ga", "--population", "6", "--generations", "3", "--episode", "2", "--validate", "2",
        "--seed", "4", "--workers", "2"]
TASK_TITLE = "ray::evaluate_chunk"  # a Ray worker's process title while it runs our task


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _session_pids(sid: int) -> list[int]:
    pids = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                if os.getsid(int(entry)) == sid:
                    pids.append(int(entry))
            except OSError:
                pass
    return pids


def _title(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")[0].decode(errors="replace")
    except OSError:
        return ""


@dataclasses.dataclass
class Cluster:
    address: str
    sid: int


@pytest.fixture(scope="module")
def cluster():
    temp = Path(tempfile.mkdtemp(prefix="gg-ray-", dir="/tmp"))  # short: Ray's socket paths must fit 107 bytes
    token = temp / "token"
    token.write_text(secrets.token_hex(32))
    saved = os.environ.get("RAY_AUTH_TOKEN_PATH")
    os.environ["RAY_AUTH_TOKEN_PATH"] = str(token)  # for `ray start`, its workers and this driver
    port = _free_port()
    log = (temp / "start.log").open("w")
    head = subprocess.Popen(
        [str(Path(sys.executable).with_name("ray")), "start", "--head", "--block", f"--port={port}",
         "--node-ip-address=127.0.0.1", "--num-cpus=2", "--include-dashboard=false", "--disable-usage-stats",
         f"--temp-dir={temp}"],
        stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline = time.monotonic() + 90
        while "Ray runtime started" not in (temp / "start.log").read_text():
            if head.poll() is not None or time.monotonic() > deadline:
                pytest.fail(f"ray start failed:\n{(temp / 'start.log').read_text()[-2000:]}")
            time.sleep(0.2)
        yield Cluster(f"127.0.0.1:{port}", head.pid)
    finally:
        head.send_signal(signal.SIGTERM)  # --block: ends its raylet, GCS and workers
        try:
            head.wait(timeout=30)
        except subprocess.TimeoutExpired:
            head.kill()
        for pid in _session_pids(head.pid):  # anything of this cluster still alive, by id
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
        log.close()
        if saved is None:
            os.environ.pop("RAY_AUTH_TOKEN_PATH", None)
        else:
            os.environ["RAY_AUTH_TOKEN_PATH"] = saved
        shutil.rmtree(temp, ignore_errors=True)


def _evolve_cli(argv: list[str], capsys) -> None:
    assert main(["evolve", "frontal", *argv, "--json"]) == 0, capsys.readouterr().err
    capsys.readouterr()


def _history_without_time(path: Path) -> list[list[str]]:
    """history.csv without its costs, wall_s and steps_simulated (the last two columns): Ray re-simulates
    the validation episode from t = 0 where the local backend continues it, so it counts more steps."""
    return [line.split(",")[:-2] for line in path.read_text().splitlines()]


def test_ray_cluster_gives_the_local_best(cluster, tmp_path, capsys):
    _evolve_cli([*TINY, "--out", str(tmp_path / "local")], capsys)
    _evolve_cli([*TINY, "--backend", "ray", "--address", cluster.address, "--out", str(tmp_path / "ray")], capsys)
    assert (tmp_path / "ray" / "best.json").read_bytes() == (tmp_path / "local" / "best.json").read_bytes()
    assert _history_without_time(tmp_path / "ray" / "history.csv") == _history_without_time(
        tmp_path / "local" / "history.csv")


def _same(a: Metrics, b: Metrics) -> bool:
    return all(
        getattr(a, f.name) == getattr(b, f.name) if f.name == "failure"
        else np.array_equal(getattr(a, f.name), getattr(b, f.name), equal_nan=True)
        for f in dataclasses.fields(Metrics))


def test_any_chunking_gives_the_same_metrics(cluster, robot):
    gait = load_gait("frontal", robot)
    config = EpisodeConfig(episode_s=2.0)
    genes = np.random.default_rng(8).random((7, Genome.of(gait, "limit-cycle").size))
    local = Evaluator(robot, gait, "limit-cycle", config, 2)
    try:
        expected = local(genes)
    finally:
        local.close()
    remote = RayEvaluator(robot, gait, "limit-cycle", config, 2, cluster.address)
    try:
        assert remote.cluster_cpus() == 2 and remote.size_of_chunks(7) == 4  # a chunk per CPU
        for size in (None, 1, 3, 7):
            remote.chunk_size = size
            assert _same(remote(genes), expected), size
        assert remote.steps_simulated == 4 * local.steps_simulated
    finally:
        remote.close()


def test_merge_keeps_rows_and_failures_in_order():
    def part(fitness: list[float], failure: tuple) -> Metrics:
        values = np.array(fitness)
        return Metrics(**{f.name: values for f in dataclasses.fields(Metrics) if f.name != "failure"},
                       failure=failure)

    merged = merge([part([1.0, -1.0], (None, "physics diverged at t=1 s")), part([2.0], (None,))])
    assert merged.fitness.tolist() == [1.0, -1.0, 2.0]
    assert merged.failure == (None, "physics diverged at t=1 s", None)
    assert merged.row(1)["failure"] == "physics diverged at t=1 s"
    assert [(s.start, s.stop) for s in chunks(7, 3)] == [(0, 3), (3, 6), (6, 7)]


def test_a_worker_killed_mid_generation_costs_a_retry_not_the_run(cluster, tmp_path):
    base = RunConfig(generations=4, population=8, episode_s=3.0, validate_s=3.0, seed=6, optimizer="ga", workers=2)
    evolve(base, tmp_path / "local")
    killed: list[int] = []
    done = threading.Event()

    def kill_a_busy_worker() -> None:
        """Poll this cluster's processes; SIGKILL the first one caught running a chunk."""
        while not done.is_set() and not killed:
            for pid in _session_pids(cluster.sid):
                if _title(pid) == TASK_TITLE:
                    os.kill(pid, signal.SIGKILL)
                    killed.append(pid)
                    break
            time.sleep(0.002)

    killer = threading.Thread(target=kill_a_busy_worker)
    killer.start()
    try:
        evolve(dataclasses.replace(base, backend="ray", address=cluster.address), tmp_path / "ray")
    finally:
        done.set()
        killer.join()
    assert killed, "no worker was caught running a task"
    assert (tmp_path / "ray" / "best.json").read_bytes() == (tmp_path / "local" / "best.json").read_bytes()


def test_an_unreachable_cluster_is_one_line_exit_2(tmp_path, capsys):
    address = f"127.0.0.1:{_free_port()}"  # nothing listens there
    assert main(["evolve", "frontal", *TINY, "--backend", "ray", "--address", address,
                 "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and address in err and "cannot reach" in err, err
    assert not (tmp_path / "run" / "checkpoint").exists()


def test_without_ray_installed_the_error_says_how_to_get_it(robot, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` now raises ImportError
    with pytest.raises(UsageError, match=r"pip install 'gaitgen\[ray\]'"):
        RayEvaluator(robot, load_gait("frontal", robot), "limit-cycle", EpisodeConfig(), 1)
