"""A run directory is one run: locked while a process works in it, resumed from itself alone."""

from __future__ import annotations

import csv
import json
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

from gaitgen.cli import main
from gaitgen.evolve.files import run_lock
from gaitgen.evolve.run import RunConfig, evolve

TINY = ["--population", "4", "--episode", "0.5", "--validate", "0.5"]
CONFIG = RunConfig(gait="frontal", population=4, generations=4, episode_s=0.5, validate_s=0.5, workers=1)


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


def test_a_second_process_is_refused_and_ctrl_c_says_how_to_resume(tmp_path: Path, capsys) -> None:
    out = tmp_path / "run"
    process = subprocess.Popen([sys.executable, "-m", "gaitgen.cli", "evolve", "frontal", "--generations", "10000",
                                *TINY, "--out", str(out)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 60
        while not ((out / "history.csv").is_file() and _rows(out / "history.csv")):
            assert process.poll() is None and time.monotonic() < deadline
            time.sleep(0.05)
        for argv in (["evolve", "frontal", *TINY, "--seed", "3", "--out", str(out)], ["evolve", "--out", str(out), "--resume"]):
            assert main(argv) == 2
            err = capsys.readouterr().err.strip()
            assert len(err.splitlines()) == 1 and "in use by another gaitgen process" in err, err
        process.send_signal(signal.SIGINT)
        _, stderr = process.communicate(timeout=60)
    finally:
        process.kill()
    assert process.returncode == 130
    assert f"gaitgen evolve --out {out} --resume" in stderr.decode()
    assert tomllib.loads((out / "run.toml").read_text())["seed"] == 0  # the first run's, not the refused one's
    done = len(_rows(out / "history.csv"))
    with run_lock(out):  # the lock went with the process
        pass
    assert main(["evolve", "--out", str(out), "--resume", "--generations", str(done), "--json"]) == 0
    assert json.loads((out / "best.json").read_text())["gait"]["name"] == "frontal"


def test_resume_from_the_directory_alone_ends_as_an_uninterrupted_run(tmp_path: Path, capsys, interrupted) -> None:
    reference = tmp_path / "reference"
    evolve(CONFIG, reference)
    out = tmp_path / "run"
    interrupted(CONFIG, out, 2)
    assert len(_rows(out / "history.csv")) == 2
    assert json.loads((out / "best.json").read_text())["generation"] <= 1  # written each generation
    assert (out / "plots" / "fitness.png").is_file()
    assert main(["evolve", "--out", str(out), "--resume", "--json"]) == 0
    capsys.readouterr()
    assert (out / "best.json").read_text() == (reference / "best.json").read_text()


def test_resume_refuses_options_that_change_the_run_and_writes_nothing(tmp_path: Path, capsys) -> None:
    out = tmp_path / "run"
    evolve(CONFIG, out)
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    for argv, needle in (
        (["--population", "10"], "--population 10 differs"),
        (["--oscillator", "sine"], "--oscillator sine differs"),
        (["--generations", "2"], "already has 4 generations"),
    ):
        assert main(["evolve", "--out", str(out), "--resume", *argv]) == 2
        assert needle in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
    assert main(["evolve", "--out", str(tmp_path / "none"), "--resume"]) == 2
    assert "no checkpoint to resume from" in capsys.readouterr().err and not (tmp_path / "none").exists()


def test_a_run_resumes_its_own_gait_from_any_directory(tmp_path: Path, capsys, monkeypatch) -> None:
    from gaitgen.gaits.file import shipped_text

    mine = shipped_text("frontal").replace('name = "frontal"', 'name = "mine"')
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "mine.toml").write_text(mine)
    out = tmp_path / "run"
    monkeypatch.chdir(tmp_path / "a")
    assert main(["evolve", "mine.toml", "--generations", "2", *TINY, "--out", str(out), "--json"]) == 0
    capsys.readouterr()
    assert (out / "gait.toml").read_text() == mine
    # elsewhere, a file of that name holds another gait: the run goes on with its own
    (tmp_path / "b").mkdir()
    (tmp_path / "b" / "mine.toml").write_text(mine.replace("alpha = 2.0", "alpha = 3.0"))
    monkeypatch.chdir(tmp_path / "b")
    assert main(["evolve", "--out", str(out), "--resume", "--generations", "3", "--json"]) == 0
    err = capsys.readouterr().err  # and says so: the file here is another
    assert "has changed since" in err and "the resume evolves the run's own copy" in err
    best = json.loads((out / "best.json").read_text())
    assert best["gait"]["toml"] == mine and best["gait"]["name"] == "mine"
    monkeypatch.chdir(tmp_path)  # and where no such file exists at all
    assert main(["evolve", "--out", str(out), "--resume", "--generations", "4", "--json"]) == 0
    done = capsys.readouterr()
    assert json.loads(done.out)["generations"] == 4 and "has changed" not in done.err
