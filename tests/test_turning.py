"""Turning gaits: an unmirrored oscillator for the Nao's one hip yaw-pitch motor, scored on heading change."""

from __future__ import annotations

import numpy as np
import pytest

from gaitgen.errors import UsageError
from gaitgen.gaits import Genome, load_gait
from gaitgen.gaits.file import parse_gait, shipped_text
from gaitgen.robots import DEFAULT_ROBOT, load
from gaitgen.sim.task import Task
from gaitgen.sim.trajectories import Trajectories


def test_the_hip_yaw_pitch_is_one_oscillator_coupled_to_the_left_leg_only() -> None:
    gait = load_gait("turn-left", load(DEFAULT_ROBOT))
    assert gait.joints == ("left_hip_pitch", "left_knee", "left_ankle_pitch", "right_hip_pitch", "right_knee",
                           "right_ankle_pitch", "left_hip_yaw")
    yaw = [c for c in gait.network.connections if "left_hip_yaw" in (c.joint_i, c.joint_j)]
    assert [(c.joint_i, c.joint_j) for c in yaw] == [("left_hip_pitch", "left_hip_yaw")]
    genome = Genome.of(gait, "limit-cycle")
    cpg = genome.cpg(np.full((2, genome.size), 0.5))
    assert cpg.shape == (2, 7)
    params = genome.decode(np.full((1, genome.size), 0.5))
    offsets = cpg.targets()[0] - cpg.state()[0][0]
    assert offsets[6] == pytest.approx(params["left_hip_yaw.offset"][0])  # not negated, not copied
    x, v = cpg.state()
    assert np.hypot(x, v)[0, 6] == pytest.approx(params["left_hip_yaw.amplitude"][0])


@pytest.mark.parametrize("edit, message", [
    (lambda t: 'target = [1.0, 0.0]\n' + t, "either target"),
    (lambda t: t.replace('turn = "left"\n', ""), "either target"),
    (lambda t: t.replace('turn = "left"', 'turn = "up"'), "fitness.turn"),
    (lambda t: t.replace('unmirrored = ["left_hip_yaw"]', 'unmirrored = ["left_hip_ya"]'), "did you mean left_hip_yaw"),
    (lambda t: t.replace("mirror = true", "mirror = false"), "unmirrored: only means something"),
])
def test_a_turning_gait_file_with_a_mistake_is_refused_by_name(edit, message: str) -> None:
    with pytest.raises(UsageError, match=message):
        parse_gait(edit(shipped_text("turn-left")), "mine.toml", load(DEFAULT_ROBOT))


def _spinning(turns: float, steps: int = 2001, dt: float = 0.005, settle: int = 100) -> Trajectories:
    """A torso standing still on the floor while its yaw grows linearly by `turns` full turns."""
    yaw = np.linspace(0.0, 2 * np.pi * turns, steps)
    torso = np.zeros((1, steps, 7))
    torso[0, :, 2] = 0.3
    torso[0, :, 3], torso[0, :, 6] = np.cos(yaw / 2), np.sin(yaw / 2)
    start = torso[0, 0].copy()
    return Trajectories(torso, np.zeros((1, steps)), np.array([-1]), [None], dt, settle, start=start)


@pytest.mark.parametrize("turns", [1.25, -0.75, 3.1])
def test_heading_change_counts_every_turn_and_turning_fitness_has_the_wanted_sign(turns: float) -> None:
    robot = load(DEFAULT_ROBOT)
    traj = _spinning(turns)
    left, right = Task.of(robot, turn=1.0), Task.of(robot, turn=-1.0)
    metrics = left.score(traj)
    assert metrics.heading_change_rad[0] == pytest.approx(2 * np.pi * turns, rel=1e-6)
    seconds = (traj.torso.shape[1] - traj.settle_steps) * traj.timestep
    assert metrics.yaw_rate_rps[0] == pytest.approx(2 * np.pi * turns / seconds, rel=1e-6)
    assert metrics.fitness[0] == pytest.approx(2 * np.pi * turns, rel=1e-6)
    assert right.score(traj).fitness[0] == pytest.approx(-2 * np.pi * turns, rel=1e-6)
    assert Task.of(robot).score(traj).fitness[0] == pytest.approx(0.0, abs=1e-9)  # a walk's fitness: no travel


def test_a_fall_ends_the_heading_count_at_the_fall() -> None:
    traj = _spinning(2.0)
    fall = 1000
    traj.torso[0, fall + 1:] = np.nan
    traj.fall_step[0] = fall
    metrics = Task.of(load(DEFAULT_ROBOT), turn=1.0).score(traj)
    assert metrics.heading_change_rad[0] == pytest.approx(2 * np.pi * 2.0 * fall / 2000, rel=1e-6)


def test_the_seeds_experiment_tabulates_each_seed_s_validated_turn(tmp_path, capsys) -> None:
    import csv
    import json

    from gaitgen.cli import main

    argv = ["experiment", "seeds", "--gait", "turn-left", "--runs", "2", "--seed", "5", "--generations", "2",
            "--episode", "2", "--validate", "2", "--out", str(tmp_path), "--json"]
    assert main(argv) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["gait"] == "turn-left" and summary["figure"] == "yaw_rate_rps" and summary["seeds"] == [5, 6]
    rows = list(csv.DictReader((tmp_path / "seeds.csv").open()))
    assert [int(r["seed"]) for r in rows] == [5, 6]
    rates = sorted(float(r["yaw_rate_rps"]) for r in rows)
    assert summary["min"] == pytest.approx(rates[0]) and summary["median"] == pytest.approx(sum(rates) / 2)
    for k, row in enumerate(rows):  # each row is its run's validated best.json
        walk = json.loads((tmp_path / "runs" / f"run{k}" / "best.json").read_text())["validation"]
        assert float(row["yaw_rate_rps"]) == pytest.approx(walk["yaw_rate_rps"])


def test_a_mirror_phase_gene_at_the_file_s_fixed_lead_builds_the_same_cpg() -> None:
    """[genes] mirror_phase: the lead and the cross weights that lock it follow the gene."""
    import re

    lead = np.pi / 4
    shipped = shipped_text("lateral-left")
    gene = re.search(r"^mirror_phase = \[.*$", shipped, re.M).group(0)
    fixed = parse_gait(shipped.replace(gene + "\n", "").replace("mirror = true", f"mirror = true\nmirror_phase = {lead!r}"),
                       "fixed.toml", load(DEFAULT_ROBOT))
    free = parse_gait(shipped.replace(gene, f"mirror_phase = [{lead - 0.3!r}, {lead + 0.3!r}]"), "free.toml", load(DEFAULT_ROBOT))
    assert fixed.mirror_phase_range is None and fixed.mirror_phase == pytest.approx(lead)
    fixed_genome, free_genome = Genome.of(fixed, "limit-cycle"), Genome.of(free, "limit-cycle")
    assert free_genome.codec.names == ["tau", "mirror_phase", *fixed_genome.codec.names[1:]]
    genes = np.random.default_rng(3).random((4, fixed_genome.size))
    middle = np.insert(genes, 1, 0.5, axis=1)  # the gene at the middle of its range: the fixed lead
    a, b = fixed_genome.cpg(genes), free_genome.cpg(middle)
    for _ in range(300):
        a.step(0.01)
        b.step(0.01)
    np.testing.assert_allclose(b.targets(), a.targets(), atol=1e-9)
    other = free_genome.cpg(np.insert(genes, 1, 1.0, axis=1))  # lead + 0.3: the legs lock 0.3 rad further apart
    for _ in range(3000):
        other.step(0.01)
    lag = np.angle(np.exp(1j * (other.phases()[:, 2] - other.phases()[:, 0])))
    np.testing.assert_allclose(lag, np.angle(np.exp(1j * (lead + 0.3 + np.pi))), atol=0.05)


def test_a_mirror_phase_gene_needs_a_mirror() -> None:
    with pytest.raises(UsageError, match="genes.mirror_phase: only means something"):
        parse_gait(shipped_text("lateral-left").replace("mirror = true", "mirror = false"), "mine.toml", load(DEFAULT_ROBOT))
