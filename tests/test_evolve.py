"""`gaitgen evolve` and `gaitgen replay` as a user runs them, small budgets."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from gaitgen.cli import main
from gaitgen.evolve.run import RunConfig, evolve

TINY = ["--population", "8", "--episode", "2", "--validate", "3"]


def run(argv: list[str], capsys) -> dict:
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out.strip().splitlines()[-1])


def test_short_evolve_beats_generation_zero(tmp_path, capsys):
    out = tmp_path / "run"
    summary = run(["evolve", "frontal", "--generations", "6", "--optimizer", "ga", "--seed", "2", *TINY,
                   "--out", str(out), "--json"], capsys)
    assert {"best_fitness", "generations", "evaluations", "wall_s", "out"} <= summary.keys()
    assert summary["generations"] == 6 and summary["evaluations"] == 6 * 9
    rows = list(csv.DictReader((out / "history.csv").open()))
    assert len(rows) == 6
    assert max(float(r["best"]) for r in rows[1:]) > float(rows[0]["best"])
    best = json.loads((out / "best.json").read_text())
    assert best["gait"]["name"] == "frontal" and best["oscillator"] == "limit-cycle"
    assert set(best["parameters"]) >= {"tau", "left_knee.offset", "left_hip_pitch-left_knee.b"}
    assert (out / "run.toml").is_file() and (out / "plots" / "fitness.png").stat().st_size > 1000


def test_same_seed_same_best_with_one_or_two_workers(tmp_path, capsys):
    for workers in ("1", "2"):
        run(["evolve", "frontal", "--generations", "3", "--seed", "5", *TINY, "--workers", workers,
             "--out", str(tmp_path / workers), "--json"], capsys)
    assert (tmp_path / "1" / "best.json").read_text() == (tmp_path / "2" / "best.json").read_text()


class _Stop(Exception):
    pass


def test_resume_after_an_interruption_ends_in_the_same_best(tmp_path):
    config = RunConfig(generations=5, population=8, episode_s=2.0, validate_s=3.0, seed=9, optimizer="ga")
    evolve(config, tmp_path / "whole")

    def interrupt(progress):
        if progress.generation == 2:
            raise _Stop

    with pytest.raises(_Stop):
        evolve(config, tmp_path / "cut", report=interrupt)
    assert json.loads((tmp_path / "cut" / "best.json").read_text())["generation"] <= 1  # written from the first generation on
    evolve(config, tmp_path / "cut", resume=True)
    assert (tmp_path / "whole" / "best.json").read_text() == (tmp_path / "cut" / "best.json").read_text()
    rows = list(csv.DictReader((tmp_path / "cut" / "history.csv").open()))
    assert [int(r["generation"]) for r in rows] == list(range(5))


def test_the_champion_is_the_same_whether_picked_every_generation_or_only_at_the_end(tmp_path, monkeypatch):
    """best.json is re-picked at most every CHAMPION_EVERY_S: the checks of an entry are a function of
    the entry, so skipping the picks in between leaves the final champion as it was."""
    import gaitgen.evolve.run as run_module

    config = RunConfig(generations=4, population=6, episode_s=2.0, validate_s=2.0, seed=3, optimizer="ga")
    monkeypatch.setattr(run_module, "CHAMPION_EVERY_S", 0.0)
    evolve(config, tmp_path / "every")
    monkeypatch.setattr(run_module, "CHAMPION_EVERY_S", float("inf"))
    evolve(config, tmp_path / "end")
    assert (tmp_path / "every" / "best.json").read_text() == (tmp_path / "end" / "best.json").read_text()


def test_cma_path_runs_and_resumes_exactly(tmp_path):
    config = RunConfig(generations=3, population=6, episode_s=2.0, validate_s=2.0, seed=4, optimizer="cma")
    evolve(config, tmp_path / "whole")
    evolve(RunConfig(**{**config.__dict__, "generations": 2}), tmp_path / "cut")
    evolve(config, tmp_path / "cut", resume=True)
    assert (tmp_path / "whole" / "best.json").read_text() == (tmp_path / "cut" / "best.json").read_text()


def test_replay_reports_the_walk_and_writes_a_video(tmp_path, capsys):
    out = tmp_path / "run"
    run(["evolve", "frontal", "--generations", "2", *TINY, "--out", str(out), "--json"], capsys)
    video = tmp_path / "walk.mp4"
    report = run(["replay", str(out / "best.json"), "--seconds", "3", "--video", str(video), "--json"], capsys)
    assert {"speed_mps", "distance_m", "drift_m", "fell", "fall_time_s", "seconds"} <= report.keys()
    assert report["seconds"] == 3 and isinstance(report["fell"], bool)
    assert (report["fall_time_s"] is None) == (not report["fell"])
    assert video.stat().st_size > 10_000 and report["video_frames"] > 10
    best = json.loads((out / "best.json").read_text())
    again = run(["replay", str(out / "best.json"), "--seconds", "3", "--json"], capsys)
    assert again["distance_m"] == report["distance_m"]  # the same walk every time
    if best["validation"]["episode_s"] == 3:
        assert again["fitness"] == pytest.approx(best["validation"]["fitness"])


def _result_file(tmp_path: Path, capsys) -> Path:
    out = tmp_path / "ok"
    run(["evolve", "frontal", "--generations", "1", *TINY, "--out", str(out), "--json"], capsys)
    return out / "best.json"


def test_a_wall_time_budget_ends_the_run_at_a_generation(tmp_path, capsys):
    """--budget: no generation starts after it; the run ends as a finished one (its champion, its plot)."""
    out = tmp_path / "budget"
    summary = run(["evolve", "frontal", "--generations", "50", "--budget", "0.0001", "--seed", "3", *TINY,
                   "--out", str(out), "--json"], capsys)
    assert summary["generations"] == 1 and (out / "best.json").is_file() and (out / "plots" / "fitness.png").is_file()
    rows = list(csv.DictReader((out / "history.csv").open()))
    assert len(rows) == 1 and int(rows[0]["steps_simulated"]) > 8 * 200  # 8 episodes of 2.5 s, 10 ms ticks


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["evolve", "nosuchgait"], "nosuchgait"),
        (["evolve", "frontal", "--population", "1"], "--population"),
        (["evolve", "frontal", "--generations", "0"], "--generations"),
        (["evolve", "frontal", "--oscillator", "vanderpol"], "--oscillator"),
        (["evolve", "frontal", "--optimizer", "pso"], "--optimizer"),
        (["evolve", "frontal", "--budget", "0"], "--budget"),
        (["evolve", "frontal", "--resume", "--out", "nothing-here"], "checkpoint"),
        (["evolve", "missing.toml"], "missing.toml"),
        (["replay", "absent.json"], "absent.json"),
        (["replay", "best.json", "--seconds", "0"], "--seconds"),
    ],
)
def test_bad_input_exits_2_and_writes_nothing(argv, needle, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err, err
    assert list(tmp_path.iterdir()) == []


def test_bad_gait_files_are_named(tmp_path, capsys):
    from importlib import resources

    source = (resources.files("gaitgen.gaits") / "frontal.toml").read_text()
    cases = {
        "inverted.toml": (source.replace("tau = [0.045, 0.11]", "tau = [0.11, 0.045]"), "genes.tau"),
        "joint.toml": (source.replace('"left_knee", "left_ankle_pitch"]\n', '"left_knee", "left_toe"]\n', 1), "left_toe"),
        "broken.toml": ("name = [", "TOML"),
        "worst.toml": (source + "\n[worlds]\ncount = 4\nworst = 0\n", "worlds.worst"),
        "unconnected.toml": ("\n".join(line for line in source.splitlines() if "[[network.connection]]" not in line
                                       and not line.startswith('joints = ["left_hip_pitch", "left_knee"]')
                                       and not line.startswith('joints = ["left_knee", "left_ankle_pitch"]')),
                             "coupled to no other oscillator"),
    }
    for name, (text, needle) in cases.items():
        path = tmp_path / name
        path.write_text(text)
        assert main(["evolve", str(path), "--out", str(tmp_path / "never")]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and needle in err, (name, err)
    assert not (tmp_path / "never").exists()


def test_bad_result_files_and_existing_runs(tmp_path, capsys):
    best = _result_file(tmp_path, capsys)
    data = json.loads(best.read_text())
    cases = {
        "corrupt.json": ("{not json", "not valid JSON"),
        "other.json": (json.dumps({**data, "format": 99}), "format"),
        "robot.json": (json.dumps({**data, "robot": "hoap-2"}), "hoap-2"),
        "params.json": (json.dumps({**data, "parameters": {"tau": 0.1}}), "missing"),
    }
    for name, (text, needle) in cases.items():
        (tmp_path / name).write_text(text)
        assert main(["replay", str(tmp_path / name)]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and needle in err, (name, err)
    # a run directory is never overwritten without --resume
    assert main(["evolve", "frontal", *TINY, "--generations", "1", "--out", str(best.parent)]) == 2
    assert "--resume" in capsys.readouterr().err
    # a resume with another configuration is refused
    assert main(["evolve", "frontal", *TINY, "--generations", "2", "--seed", "77", "--out", str(best.parent),
                 "--resume"]) == 2
    assert "seed" in capsys.readouterr().err


DATA = Path(__file__).parent / "data"


def test_a_known_walk_walks_and_a_known_bad_gait_falls_every_time(capsys):
    """A gait found by `gaitgen evolve frontal` (seed 0) still walks; extreme genes still fall."""
    walk = [run(["replay", str(DATA / "frontal-walk.json"), "--seconds", "8", "--json"], capsys) for _ in range(2)]
    assert walk[0] == walk[1]
    assert not walk[0]["fell"] and walk[0]["speed_mps"] > 0.12 and walk[0]["drift_m"] < 0.1 * walk[0]["distance_m"]

    import numpy as np

    from gaitgen.control.timeline import EpisodeConfig
    from gaitgen.gaits import load_gait
    from gaitgen.robots import DEFAULT_ROBOT, load
    from gaitgen.sim.evaluate import Evaluator

    robot = load(DEFAULT_ROBOT)
    evaluator = Evaluator(robot, load_gait("frontal", robot), "limit-cycle", EpisodeConfig(episode_s=4), 1)
    try:
        extreme = np.ones((2, evaluator.genome.size))  # slowest period, largest swings, deepest crouch
        extreme[1, :] = 0.0
        extreme[1, 0] = 1.0
        first, second = evaluator(extreme), evaluator(extreme)
    finally:
        evaluator.close()
    assert first.fell.all() and np.array_equal(first.fall_time_s, second.fall_time_s)
