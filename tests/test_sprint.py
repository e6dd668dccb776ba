"""The sprint: a gait's [sprint] table steps the CPG's tau within every episode (one schedule for
evolution, validation, replay, deploy's plan and the experiment), and the shipped frontal-sprint
walk gets faster as its frequency rises."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from gaitgen.cli import main
from gaitgen.control.gait import GaitController, command_chunks, open_loop_commands
from gaitgen.control.shaping import cpg_targets
from gaitgen.control.timeline import EpisodeConfig
from gaitgen.errors import UsageError
from gaitgen.gaits import Genome, load_gait, parse_gait
from gaitgen.robots import DEFAULT_ROBOT, load
from gaitgen.sim.evaluate import Evaluator

SPRINT_TOML = (Path(__file__).resolve().parents[1] / "src" / "gaitgen" / "gaits" / "frontal-sprint.toml").read_text()
TABLE = "[sprint]\ntau_factors = [1.5, 1.0]\nsegments = 3\n"


@pytest.fixture(scope="module")
def robot():
    return load(DEFAULT_ROBOT)


def _periods(signal: np.ndarray, dt: float) -> float:
    """Mean period of a signal from its upward crossings of its midrange (interpolated between ticks)."""
    centred = signal - (signal.max() + signal.min()) / 2
    up = np.flatnonzero((centred[:-1] < 0) & (centred[1:] >= 0))
    at = up + centred[up] / (centred[up] - centred[up + 1])
    return float((at[-1] - at[0]) / (len(at) - 1) * dt)


def test_a_sprint_gait_steps_tau_through_the_episode_without_a_jump(robot) -> None:
    gait = load_gait("frontal-sprint", robot)
    assert gait.sprint == pytest.approx((1.5, 1.5 ** 0.5, 1.0))
    genome = Genome.of(gait, "limit-cycle")
    genes = np.array([np.full(genome.size, 0.3), np.full(genome.size, 0.7)])
    evaluator = Evaluator(robot, gait, "limit-cycle", EpisodeConfig(episode_s=18.0), workers=1)
    try:
        commands = evaluator.commands(genes)  # the evaluation's own command path
    finally:
        evaluator.close()
    config, dt = evaluator.config, robot.biped.physics.control_period
    assert config.tau_factors == gait.sprint
    segment = config.segment_ticks(robot)
    hip = robot.joint_ids(("LHipPitch",))[0]
    for row in range(len(genes)):  # the couplings shift a network's period off 2 pi tau, by the same ratio at any tau
        held = [np.flatnonzero(segment == k)[250:] for k in (0, 2)]  # past the settle and each change's transient
        first, last = (_periods(commands[row, ticks, hip], dt) for ticks in held)
        assert first / last == pytest.approx(gait.sprint[0] / gait.sprint[-1], rel=0.01)
    # the CPG's own output at each change: no step larger than the faster cycle's own steps
    targets = cpg_targets(genome.cpg(genes), config, robot)
    step = np.abs(np.diff(targets, axis=1)).max(axis=2)
    for change in np.flatnonzero(np.diff(segment)) + 1:
        around, before = step[:, change - 1 : change + 1].max(axis=1), step[:, change - 101 : change - 1].max(axis=1)
        assert (around <= 1.3 * before).all()


def test_the_schedule_is_set_params_on_the_running_oscillator_in_every_path(robot) -> None:
    gait = load_gait("frontal-sprint", robot)
    genome = Genome.of(gait, "limit-cycle")
    genes = np.full((1, genome.size), 0.5)
    config = EpisodeConfig(episode_s=3.0).for_gait(gait)
    dt, factors = robot.biped.physics.control_period, config.tau_factor_ticks(robot)
    manual, osc, tau = [], genome.cpg(genes), genome.decode(genes)["tau"]
    for tick in range(config.ticks(robot)):
        manual.append(osc.targets()[0])
        osc.set_params(tau=tau * factors[tick])
        osc.step(dt)
    assert np.array_equal(cpg_targets(genome.cpg(genes), config, robot)[0], np.array(manual))
    # its controller tick by tick (as a closed loop calls it) sends the chunked open loop's commands, bit for bit
    ids = robot.joint_ids(gait.joints)
    controller = GaitController(robot, ids, genome.cpg(genes), config)
    closed = np.stack([controller(tick, None) for tick in range(config.ticks(robot))], axis=1)
    assert np.array_equal(closed, open_loop_commands(robot, ids, genome.cpg(genes), config))
    # a continued episode (validation's resume) integrates the ticks it skips on the same schedule
    later = GaitController(robot, ids, genome.cpg(genes), config)
    tail = np.concatenate(list(command_chunks(robot, later, config, start_tick=100)), axis=1)
    assert np.array_equal(tail, closed[:, 100:])


def test_deploy_s_plan_and_its_live_cpg_send_the_replay_s_commands(robot) -> None:
    from gaitgen.naoqi.deploy import gait_job
    from gaitgen.naoqi.plan import make_plan
    from gaitgen.results import read_result

    result = read_result("frontal-sprint")
    plan = make_plan(robot, result, 6.0)
    assert plan.config.tau_factors == result.gait.sprint
    evaluator = Evaluator(robot, result.gait, result.oscillator, result.episode(6.0), workers=1)
    try:
        assert np.array_equal(plan.commands, evaluator.commands(result.genes[None])[0])
    finally:
        evaluator.close()
    controller = gait_job(plan).controller  # what deploy's loop runs, tick by tick
    live = [controller(k, None)[0] for k in range(len(plan.commands))]
    assert np.array_equal(np.array(live), plan.commands)


def test_evolution_with_a_sprint_table_is_reproducible_and_its_validation_is_its_replay(tmp_path: Path, capsys) -> None:
    tiny = ["--generations", "2", "--population", "4", "--episode", "1.5", "--validate", "3", "--seed", "3", "--json"]
    for run in ("a", "b"):
        assert main(["evolve", "frontal-sprint", *tiny, "--out", str(tmp_path / run)]) == 0
    capsys.readouterr()
    best = [json.loads((tmp_path / run / "best.json").read_text()) for run in ("a", "b")]
    assert best[0] == best[1]
    assert main(["replay", str(tmp_path / "a" / "best.json"), "--seconds", "3", "--json"]) == 0
    replayed = json.loads(capsys.readouterr().out)
    assert replayed["distance_m"] == pytest.approx(best[0]["validation"]["distance_m"], abs=1e-9)


@pytest.mark.parametrize("table, needle", [
    (TABLE.replace("segments = 3", "segments = 1"), "sprint.segments: must be >= 2"),
    (TABLE.replace("segments = 3", "segments = 2.5"), "sprint.segments: must be a whole number"),
    (TABLE.replace("segments = 3\n", ""), "sprint.segments: missing"),
    (TABLE.replace("[1.5, 1.0]", "[1.5, 0.0]"), "sprint.tau_factors[1]: must be > 0"),
    (TABLE.replace("[1.5, 1.0]", "[1.5]"), "sprint.tau_factors: must be a pair"),
    (TABLE.replace("[1.5, 1.0]", "[1.2, 1.2]"), "sprint.tau_factors: first and last are both 1.2"),
    (TABLE + "ramp = true\n", "sprint.ramp: unknown key"),
])
def test_the_gait_file_refuses_a_bad_sprint_table_by_key(table: str, needle: str) -> None:
    text = SPRINT_TOML[: SPRINT_TOML.rindex("[sprint]")] + table
    with pytest.raises(UsageError) as error:
        parse_gait(text, "mine.toml")
    assert needle in str(error.value) and len(str(error.value).splitlines()) == 1


def test_the_shipped_sprint_walk_gets_faster_as_its_frequency_rises(tmp_path: Path, capsys) -> None:
    assert main(["experiment", "sprint", "--hold", "5", "--out", str(tmp_path), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["gait"] == "frontal-sprint" and summary["frequency_span"] >= 1.5
    assert not summary["fell"] and None not in summary["speed_mps"]
    assert summary["last_speed_mps"] > summary["first_speed_mps"]
    assert list(summary["lanes"]) == ["frontal-sprint", "frontal"]  # the plain walk beside it
    for lane in summary["lanes"].values():
        assert lane["max_jump_ratio"] < 1.3
    rows = (tmp_path / "segments.csv").read_text().splitlines()
    assert rows[0] == "lane,segment,tau_factor,tau,frequency_hz,speed_mps" and len(rows) == 1 + 2 * 5
    assert (tmp_path / "sprint.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
