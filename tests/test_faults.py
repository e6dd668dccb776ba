"""Faults a long run must survive or refuse cleanly: SIGKILL and resume, a checkpoint write cut
half-way (full disk), an output directory that turns unwritable, diverging simulations, bad files.

Every run here is the same tiny GA run (local backend), so one uninterrupted reference serves all.
"""

from __future__ import annotations

import csv
import errno
import json
import os
import pickle
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from gaitgen.cli import main
from gaitgen.errors import UsageError
from gaitgen.evolve.files import read_checkpoint
from gaitgen.evolve.run import RunConfig, evolve
from gaitgen.sim.evaluate import Evaluator
from gaitgen.sim.task import FAILED_FITNESS

GENERATIONS = 6
ARGS = ["--optimizer", "ga", "--population", "8", "--generations", str(GENERATIONS), "--episode", "2",
        "--validate", "2", "--seed", "3", "--workers", "2"]
CONFIG = RunConfig(optimizer="ga", population=8, generations=GENERATIONS, episode_s=2.0, validate_s=2.0, seed=3,
                   workers=2)


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    """The uninterrupted run every interrupted one must end equal to."""
    out = tmp_path_factory.mktemp("reference") / "run"
    evolve(CONFIG, out)
    return out


def _rows(path: Path) -> list[dict[str, str]]:
    return list(csv.DictReader(path.open()))


def _snapshot(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() if p.is_file() else b"<dir>" for p in sorted(root.rglob("*"))}


def _exit_2(argv: list[str], needle: str, capsys) -> str:
    """Exit code 2 and one error line naming `needle`, last on stderr (after any progress lines)."""
    assert main(argv) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    errors = [line for line in lines if line.startswith("error:")]
    assert errors == lines[-1:] and needle in errors[0], lines
    return errors[0]


def _resume_and_compare(out: Path, reference: Path) -> None:
    """Resumed as a user would after the damage: the directory alone, its settings read from run.toml."""
    assert main(["evolve", "--out", str(out), "--resume", "--json"]) == 0
    assert (out / "best.json").read_bytes() == (reference / "best.json").read_bytes()
    assert [int(r["generation"]) for r in _rows(out / "history.csv")] == list(range(GENERATIONS))


# --- a killed process --------------------------------------------------------------------------

def test_sigkill_at_a_random_generation_then_resume_ends_equal(reference, tmp_path):
    chooser = random.Random()
    generation = chooser.randint(1, GENERATIONS - 2)  # kill once this many generations are on disk...
    delay = chooser.uniform(0.0, 0.15)  # ...and a random moment into the next one
    out = tmp_path / "run"
    process = subprocess.Popen([sys.executable, "-m", "gaitgen.cli", "evolve", "frontal", *ARGS, "--out", str(out)],
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120
        while not ((out / "history.csv").is_file() and len(_rows(out / "history.csv")) >= generation):
            assert process.poll() is None, process.stderr.read().decode()
            assert time.monotonic() < deadline, "the run never reached the generation to kill it at"
            time.sleep(0.005)
        time.sleep(delay)
        process.send_signal(signal.SIGKILL)
    finally:
        process.kill()
        process.wait()
        process.stderr.close()
    context = f"killed after generation {generation} + {delay:.3f} s"
    assert process.returncode == -signal.SIGKILL, context
    saved = read_checkpoint(out / "checkpoint")["generation"]
    assert json.loads((out / "best.json").read_text())["generation"] < saved, context  # kept every generation
    assert generation <= saved < GENERATIONS, context
    _resume_and_compare(out, reference)


# --- a write cut half-way: full disk -----------------------------------------------------------

def _is_checkpoint_temp(path: Path) -> bool:
    """The temporary file a checkpoint is written to before its rename (beside it, hidden)."""
    return path.name.startswith(".checkpoint")


def test_checkpoint_write_cut_half_way_keeps_the_previous_one(reference, tmp_path, monkeypatch, capsys):
    cut_at = 3  # the 4th checkpoint write (after generation index 3) runs out of disk
    out = tmp_path / "run"
    writes: list[int] = []  # bytes stored by each checkpoint write
    real_write_bytes = Path.write_bytes

    def write_bytes_on_a_filling_disk(self: Path, data: bytes) -> int:
        if not _is_checkpoint_temp(self):
            return real_write_bytes(self, data)
        if len(writes) < cut_at:
            writes.append(real_write_bytes(self, data))
            return writes[-1]
        writes.append(real_write_bytes(self, data[: len(data) // 2]))
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(Path, "write_bytes", write_bytes_on_a_filling_disk)
    err = _exit_2(["evolve", "frontal", *ARGS, "--out", str(out)], "No space left on device", capsys)
    monkeypatch.undo()
    assert "checkpoint" in err
    assert 0 < writes[cut_at] < writes[0]  # half a checkpoint really was on disk
    assert not any(p.name.startswith(".") for p in out.iterdir())
    assert json.loads((out / "best.json").read_text())["generation"] < cut_at  # the last whole generation's
    assert read_checkpoint(out / "checkpoint")["generation"] == cut_at
    assert len(_rows(out / "history.csv")) == cut_at
    _resume_and_compare(out, reference)


# --- an output directory that is or turns unwritable -------------------------------------------

def test_output_directory_turning_unwritable_stops_with_an_intact_checkpoint(reference, tmp_path, monkeypatch):
    """As root chmod does not stop writes, so there the kernel's EACCES is injected instead."""
    out = tmp_path / "run"
    as_root = os.geteuid() == 0
    real_write_bytes = Path.write_bytes
    locked = []

    def write_bytes_denied(self: Path, data: bytes) -> int:
        if locked and self.parent == out:
            raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), str(self))
        return real_write_bytes(self, data)

    def lock(progress) -> None:
        if progress.generation == 2 and not locked:
            locked.append(True)
            if not as_root:
                out.chmod(0o500)

    if as_root:
        monkeypatch.setattr(Path, "write_bytes", write_bytes_denied)
    try:
        with pytest.raises(UsageError, match="cannot write .*checkpoint: Permission denied") as error:
            evolve(CONFIG, out, report=lock)
    finally:
        out.chmod(0o755)
        monkeypatch.undo()
    assert len(str(error.value).splitlines()) == 1
    assert read_checkpoint(out / "checkpoint")["generation"] == 2
    assert not any(p.name.startswith(".") for p in out.iterdir())
    _resume_and_compare(out, reference)


def test_an_output_path_that_cannot_be_a_directory_is_refused(tmp_path, capsys):
    (tmp_path / "a-file").write_text("not a directory")
    before = _snapshot(tmp_path)
    _exit_2(["evolve", "frontal", *ARGS, "--out", str(tmp_path / "a-file" / "run")], "a-file", capsys)
    assert _snapshot(tmp_path) == before


# --- diverging simulations ---------------------------------------------------------------------

def test_diverging_candidates_are_failed_with_a_reason_and_the_run_goes_on(tmp_path, monkeypatch):
    """Commands are clipped and slewed, the CPG's energy bounded: no gene of a valid gait can blow the
    physics up. So the genes' own commands are poisoned: each batch's candidate with the longest
    period gets a NaN joint target 0.3 s in (still settling, so it has not fallen yet); the real engine, scoring and history do the rest."""
    chunks = Evaluator._command_chunks

    def poisoned(self, genes, config, start_tick=0):
        target, start = (int(np.argmax(genes[:, 0])) if len(genes) > 1 else None), start_tick
        for chunk in chunks(self, genes, config, start_tick):  # the engine streams the commands chunk by chunk
            if target is not None:
                chunk = chunk.copy()
                chunk[target, max(0, 30 - start) :, 0] = np.nan
            start += chunk.shape[1]
            yield chunk

    monkeypatch.setattr(Evaluator, "_command_chunks", poisoned)
    monkeypatch.chdir(tmp_path)  # MuJoCo logs the NaN warning to MUJOCO_LOG.TXT in the working directory
    out = tmp_path / "run"
    evolve(RunConfig(**{**CONFIG.__dict__, "generations": 3}), out)
    rows = _rows(out / "history.csv")
    assert len(rows) == 3
    for row in rows:
        assert row["failed"] == "1" and row["failure"].startswith("physics diverged"), row
        assert float(row["best"]) > FAILED_FITNESS
    best = json.loads((out / "best.json").read_text())
    assert best["metrics"]["failure"] is None and best["fitness"] > FAILED_FITNESS


# --- bad files and values (those test_evolve.py does not cover) --------------------------------

def test_a_corrupt_or_foreign_checkpoint_is_refused_on_resume(reference, tmp_path, capsys):
    whole = (reference / "checkpoint").read_bytes()
    state = pickle.loads(whole)
    cases = {
        "garbage": (b"\x80\x04not a pickle at all", "is corrupt"),
        "truncated": (whole[: len(whole) // 2], "is corrupt"),
        "format": (pickle.dumps({**state, "format": 99}), "format 1"),
        "gait": (pickle.dumps({**state, "config": {**state["config"], "gait": "lateral"}}), "gait"),
    }
    for name, (data, needle) in cases.items():
        out = tmp_path / name
        out.mkdir()
        (out / "checkpoint").write_bytes(data)
        before = _snapshot(out)
        err = _exit_2(["evolve", "frontal", *ARGS, "--out", str(out), "--resume"], needle, capsys)
        assert name == "gait" or str(out / "checkpoint") in err, err
        assert _snapshot(out) == before, name


def test_an_empty_gene_range_is_named(tmp_path, capsys):
    from importlib import resources

    source = (resources.files("gaitgen.gaits") / "frontal.toml").read_text()
    gait = tmp_path / "empty.toml"
    gait.write_text(source.replace("left_ankle_pitch = [0.02, 0.30]", "left_ankle_pitch = [0.1, 0.1]"))
    _exit_2(["evolve", str(gait), "--out", str(tmp_path / "never")], "genes.amplitude.left_ankle_pitch", capsys)
    assert not (tmp_path / "never").exists()


def test_bad_result_files_are_named(reference, tmp_path, capsys):
    data = json.loads((reference / "best.json").read_text())
    cases = {
        "oscillator.json": ({**data, "oscillator": "vanderpol"}, "vanderpol"),
        "no-format.json": ({k: v for k, v in data.items() if k != "format"}, "not a gaitgen result"),
        "not-a-result.json": ([1, 2, 3], "not a gaitgen result"),
        "gait-name.json": ({**data, "gait": "frontal"}, "'gait'"),
        "gait-toml.json": ({**data, "gait": {"name": "frontal", "toml": "name = ["}}, "TOML"),
    }
    for name, (content, needle) in cases.items():
        (tmp_path / name).write_text(json.dumps(content))
        before = _snapshot(tmp_path)
        err = _exit_2(["replay", str(tmp_path / name), "--seconds", "1"], needle, capsys)
        assert name in err, err
        assert _snapshot(tmp_path) == before
