"""The simulated experiments (arm-sync, sprint, oscillator-selection, frontal) and the lateral gaits,
through the CLI with tiny budgets: population 8, 2 generations, 2 s episodes."""

from __future__ import annotations

import contextlib
import csv
import io
import json
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from gaitgen.cli import main
from gaitgen.cpg import phase_difference, trajectory
from gaitgen.gaits import Genome, load_gait

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
TINY = ["--runs", "2", "--generations", "2", "--population", "8", "--episode", "2", "--validate", "2"]


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> dict:
    assert main([*argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out.strip().splitlines()[-1])


def _assert_png(path: Path, min_bytes: int = 20_000) -> None:
    assert path.read_bytes()[:8] == PNG_MAGIC
    assert path.stat().st_size > min_bytes  # a real figure, not an empty canvas


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open() as file:
        return list(csv.DictReader(file))


@pytest.fixture(scope="module")
def frontal(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    """The frontal study with a tiny budget (its directory and summary); its runs feed the sprint."""
    out = tmp_path_factory.mktemp("frontal")
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert main(["experiment", "frontal", *TINY, "--seconds", "3", "--out", str(out), "--json"]) == 0
    return out, json.loads(printed.getvalue())


def test_arm_sync_locks_the_simulated_shoulders_at_0_and_pi(tmp_path: Path, capsys) -> None:
    summary = _run(capsys, "experiment", "arm-sync", "--seconds", "12", "--out", str(tmp_path))
    assert abs(summary["in_phase_rad"]) < 0.1
    assert abs(summary["anti_phase_rad"] - np.pi) < 0.1
    assert 0.8 < summary["amplitude_ratio"] < 1.2  # the servos follow the swing
    _assert_png(tmp_path / "arm_sync.png")
    rows = _rows(tmp_path / "arm_sync.csv")
    assert len(rows) == 1200
    assert {"t_s", "in_phase_LShoulderPitch_angle", "anti_phase_RShoulderPitch_cpg"} <= rows[0].keys()


def test_frontal_study_writes_its_figures_and_table(frontal) -> None:
    out, summary = frontal
    assert {"best_run", "best_validated_speed_mps", "parameters", "tracking_rms_rad", "final_fitness_mean"} <= summary.keys()
    assert set(summary["tracking_rms_rad"]) == {"left_hip_pitch", "left_knee", "left_ankle_pitch", "right_hip_pitch",
                                                "right_knee", "right_ankle_pitch"}
    for name in ("fitness.png", "joints.png", "parameters.png"):
        _assert_png(out / name)
    _assert_png(out / "filmstrip.png", 50_000)
    parameters = _rows(out / "parameters.csv")
    assert parameters[0]["name"] == "tau" and "left_hip_pitch-left_knee.b" in {row["name"] for row in parameters}
    assert float(parameters[0]["value"]) == pytest.approx(summary["parameters"]["tau"], rel=1e-5)
    joints = _rows(out / "joints.csv")
    assert {"left_knee_command", "right_ankle_pitch_angle"} <= joints[0].keys()
    assert len(_rows(out / "fitness.csv")) == 2
    assert sorted(p.name for p in (out / "runs").iterdir()) == ["run0", "run1"]


def test_frontal_study_resumes_its_finished_runs(frontal, capsys) -> None:
    out, summary = frontal
    again = _run(capsys, "experiment", "frontal", *TINY, "--seconds", "3", "--out", str(out))
    assert again["best_validated_fitness"] == summary["best_validated_fitness"]
    assert again["parameters"] == summary["parameters"]


def test_sprint_runs_a_result_on_the_schedule_beside_the_plain_walk(frontal, tmp_path: Path, capsys) -> None:
    out, _ = frontal
    result = out / "runs" / "run0" / "best.json"
    summary = _run(capsys, "experiment", "sprint", str(result), "--start", "1", "--steps", "2", "--hold", "5",
                   "--out", str(tmp_path))
    assert {"speed_mps", "frequency_hz", "first_speed_mps", "last_speed_mps", "frequency_span", "lanes"} <= summary.keys()
    lanes = summary["lanes"]
    assert list(lanes) == ["run0", "frontal"]  # --contrast: the shipped plain walk by default
    for lane in lanes.values():
        assert len(lane["speed_mps"]) == 3 and len(lane["jump_ratio"]) == 2
        assert lane["frequency_hz"][2] > lane["frequency_hz"][1] > lane["frequency_hz"][0]
        # a change of tau bends the limit cycle's output: no step much bigger than those of the second before
        assert lane["max_jump_ratio"] < 1.5
    assert summary["tau_factors"] == pytest.approx([1.0, 0.9, 0.81])
    _assert_png(tmp_path / "sprint.png")
    rows = _rows(tmp_path / "sprint.csv")
    assert len(rows) == 50 + 3 * 500
    assert {"run0_speed_mps", "frontal_frequency_hz", "frontal_left_hip_pitch_cpg_rad"} <= rows[0].keys()


@pytest.mark.parametrize("kind", ["limit-cycle", "sine", "fourier"])
def test_every_oscillator_model_stays_continuous_through_a_tau_schedule(kind: str) -> None:
    from gaitgen.control.shaping import cpg_targets
    from gaitgen.control.timeline import EpisodeConfig
    from gaitgen.robots import DEFAULT_ROBOT, load

    robot = load(DEFAULT_ROBOT)
    genome = Genome.of(load_gait("frontal"), kind)
    config = EpisodeConfig(episode_s=12.0, tau_factors=(1.0, 0.8, 0.64, 0.512))
    step = np.abs(np.diff(cpg_targets(genome.cpg(np.full((1, genome.size), 0.5)), config, robot)[0], axis=0)).max(axis=1)
    for change in np.flatnonzero(np.diff(config.segment_ticks(robot))) + 1:  # phase-integrating: no jump
        assert step[change - 1 : change + 1].max() <= 1.3 * step[change - 100 : change - 1].max()


def test_oscillator_selection_compares_the_three_models(tmp_path: Path, capsys) -> None:
    summary = _run(capsys, "experiment", "oscillator-selection", *TINY, "--out", str(tmp_path))
    assert set(summary["final_fitness"]) == {"limit-cycle", "sine", "fourier"}
    assert set(summary["evaluations_per_run"].values()) == {2 * 9}  # the same budget for every model
    assert set(summary["mann_whitney"]) == {"limit-cycle vs sine", "limit-cycle vs fourier", "sine vs fourier"}
    assert all(0 <= test["p"] <= 1 for test in summary["mann_whitney"].values())
    _assert_png(tmp_path / "oscillator_selection.png")
    assert len(_rows(tmp_path / "runs.csv")) == 6
    assert (tmp_path / "final_fitness.csv").read_text().startswith("oscillator,mean,std,median,min,max\n")
    assert len((tmp_path / "final_fitness.csv").read_text().splitlines()) == 4  # one table: header + 3 models
    # the same --out with other settings: refused, naming the setting (experiments have no --resume)
    assert main(["experiment", "oscillator-selection", *TINY, "--population", "6", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "holds a run with another population" in err and "--resume" not in err
    assert len(_rows(tmp_path / "rank_tests.csv")) == 3 and "p" in _rows(tmp_path / "rank_tests.csv")[0]
    generations = _rows(tmp_path / "generations.csv")
    assert len(generations) == 3 * 2 and {"best_mean", "mean_std"} <= generations[0].keys()


def test_oscillator_selection_needs_two_runs(tmp_path: Path, capsys) -> None:
    assert main(["experiment", "oscillator-selection", "--runs", "1", "--out", str(tmp_path)]) == 2
    assert "--runs" in capsys.readouterr().err


@pytest.mark.parametrize("name, direction", [("lateral-left", 1.0), ("lateral-right", -1.0)])
def test_lateral_gaits_load_and_random_genes_rarely_fall(robot, name: str, direction: float) -> None:
    from gaitgen.control.timeline import EpisodeConfig
    from gaitgen.sim.evaluate import Evaluator

    gait = load_gait(name, robot)
    assert gait.joints == ("left_hip_roll", "left_ankle_roll", "right_hip_roll", "right_ankle_roll")
    assert tuple(gait.target_direction) == (0.0, direction)
    evaluator = Evaluator(robot, gait, "limit-cycle", EpisodeConfig(episode_s=3.0), workers=2)
    try:
        metrics = evaluator(np.random.default_rng(1).random((16, evaluator.genome.size)))
    finally:
        evaluator.close()
    assert metrics.fell.mean() <= 0.25
    assert all(f is None for f in metrics.failure)


@pytest.mark.parametrize("name, sign", [("lateral-left", 1.0), ("lateral-right", -1.0)])
def test_lateral_cross_coupling_locks_the_legs_at_the_mirror_phase(name: str, sign: float) -> None:
    """The right leg does, sign flipped, what the left does, its lead (a gene) ahead: the cross
    weights must lock the limit cycles there whatever the in-leg genes are."""
    gait = load_gait(name)
    genome = Genome.of(gait, "limit-cycle")
    genes = np.random.default_rng(2).random((4, genome.size))
    leads = genome.decode(genes)["mirror_phase"]
    assert gait.mirror and np.all(sign * leads > 0)  # the file fixes the direction of the lead
    x = trajectory(genome.cpg(genes), 2000, 0.01)[:, -600:]
    for candidate, lead in zip(x, leads):
        for left, right in ((0, 2), (1, 3)):  # hip roll, ankle roll
            assert phase_difference(-candidate[:, right], candidate[:, left], 0.01) == pytest.approx(lead, abs=0.02)


def test_heading_weight_is_read_and_checked(tmp_path: Path) -> None:
    from gaitgen.errors import UsageError

    assert load_gait("frontal").heading_weight == 0.0
    text = (resources.files("gaitgen.gaits") / "lateral-left.toml").read_text()
    assert load_gait("lateral-left").heading_weight > 0
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("heading_weight = ", "heading_weight = -"))
    with pytest.raises(UsageError, match="heading_weight"):
        load_gait(str(bad))


def test_tiny_lateral_evolve_writes_a_replayable_result(tmp_path: Path, capsys) -> None:
    out = tmp_path / "run"
    summary = _run(capsys, "evolve", "lateral-left", "--generations", "2", "--population", "8", "--episode", "2",
                   "--validate", "2", "--out", str(out))
    assert summary["generations"] == 2
    best = json.loads((out / "best.json").read_text())
    assert best["gait"]["name"] == "lateral-left" and "left_hip_roll-left_ankle_roll.b" in best["parameters"]
    replay = _run(capsys, "replay", str(out / "best.json"), "--seconds", "2")
    assert replay["fitness"] == pytest.approx(best["validation"]["fitness"])


def test_heading_weight_penalises_a_turn_only_when_asked() -> None:
    from gaitgen.sim.task import Task
    from gaitgen.sim.trajectories import Trajectories

    dt, steps, settle = 0.01, 1100, 100
    moving = np.clip((np.arange(steps) + 1 - settle) * dt, 0, None)
    yaw = 0.03 * moving  # 0.3 rad over the 10 s episode, walking 0.1 m/s along +y
    torso = np.zeros((1, steps, 7))
    torso[0, :, 1], torso[0, :, 2] = 0.1 * moving, 0.3
    torso[0, :, 3], torso[0, :, 6] = np.cos(yaw / 2), np.sin(yaw / 2)
    traj = Trajectories(torso, np.ones((1, steps)), np.array([-1]), [None], dt, settle,
                        start=np.array([0, 0, 0.3, 1, 0, 0, 0.0]))
    plain = Task(np.array([0.0, 1.0]), mass_kg=5.0, stand_height=0.3).score(traj)
    weighted = Task(np.array([0.0, 1.0]), mass_kg=5.0, stand_height=0.3, heading_weight=0.5).score(traj)
    assert plain.fitness[0] == pytest.approx(1.0, rel=1e-3)
    assert weighted.fitness[0] == pytest.approx(1.0 - 0.5 * 0.3, rel=1e-3)
    assert weighted.heading_change_rad[0] == pytest.approx(0.3, abs=1e-3)
