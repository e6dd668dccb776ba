"""Perturbed worlds (`sim.worlds`) and `gaitgen robustness` on the shipped test walk."""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

import mujoco
import numpy as np
import pytest

from gaitgen.checks.robustness import summarise
from gaitgen.cli import main
from gaitgen.control.gait import gait_controller
from gaitgen.control.timeline import EpisodeConfig
from gaitgen.gaits import Genome, load_gait
from gaitgen.playback.replay import replay
from gaitgen.results import read_result
from gaitgen.sim.engine import closed_loop
from gaitgen.sim.in_worlds import simulate
from gaitgen.sim.task import Task
from gaitgen.sim.worlds import Box, BumpField, Push, Ranges, World, draw, push_step

WALK = Path(__file__).parent / "data" / "frontal-walk.json"
SECONDS = 3.0


@pytest.fixture(scope="module")
def walk():
    return read_result(WALK)


def _run(robot, walk, worlds, commands=None):
    config = walk.episode(SECONDS)
    commands = walk.commands(robot, config) if commands is None else commands
    traj = simulate(robot, worlds, config, walk.task(robot), commands=commands, workers=2)
    return traj, walk.task(robot).score(traj)


def test_worlds_are_reproducible_from_the_seed_and_stay_in_their_ranges() -> None:
    ranges = Ranges()
    first, again = draw(np.random.default_rng(7), ranges, 6), draw(np.random.default_rng(7), ranges, 6)
    assert first == again and first[0] == World() and len(first) == 6
    assert draw(np.random.default_rng(8), ranges, 6)[1:] != first[1:]
    for world in first[1:]:
        assert ranges.friction[0] <= world.friction_scale <= ranges.friction[1]
        assert ranges.mass[0] <= world.mass_scale <= ranges.mass[1]
        assert ranges.servo_gain[0] <= world.servo_gain_scale <= ranges.servo_gain[1]
        assert 0 <= world.delay_ticks <= 2 and 0 <= world.slope_deg <= 3 and 0 <= world.push.impulse_Ns <= 2
        assert world.boxes() == dataclasses.replace(world).boxes()  # a field's boxes come from its seed
        assert all(b.height <= ranges.bump_height_m[1] for b in world.boxes())


def test_the_nominal_world_is_a_plain_replay_bit_for_bit(robot, walk) -> None:
    _, plain = replay(walk, SECONDS)
    traj, _ = _run(robot, walk, [World(), World(friction_scale=0.6)])
    assert np.array_equal(traj.torso[0], plain.torso[0], equal_nan=True)
    assert np.array_equal(traj.power[0], plain.power[0])
    assert not np.array_equal(traj.torso[1], plain.torso[0], equal_nan=True)


def test_a_push_changes_the_trajectory_after_it_and_a_big_one_from_behind_fells_the_walk(robot, walk) -> None:
    small, big = World(push=Push(1.0, 0.3, 0.0)), World(push=Push(1.0, 5.0, 0.0))
    traj, metrics = _run(robot, walk, [World(), small, big])
    step = push_step(robot, small, walk.episode(SECONDS))
    assert np.array_equal(traj.torso[0, :step], traj.torso[1, :step])  # the same up to the push
    # one step after it the torso has moved dv dt further along the push (dv = impulse / mass)
    dv = 0.3 / mujoco.mj_getTotalmass(robot.model)
    moved = (traj.torso[1, step, 0] - traj.torso[1, step - 1, 0]) - (traj.torso[0, step, 0] - traj.torso[0, step - 1, 0])
    assert moved == pytest.approx(dv * robot.model.opt.timestep, rel=0.2)  # the feet's friction takes a little within the step
    assert not metrics.fell[0] and not metrics.fell[1] and metrics.fell[2]
    assert metrics.distance_m[1] != metrics.distance_m[0]


def test_a_delay_is_the_commands_shifted_with_the_stand_pose_held_before(robot, walk) -> None:
    commands = walk.commands(robot, walk.episode(SECONDS))
    shifted = np.concatenate([np.tile(robot.stand_ctrl, (2, 1)), commands[:-2]])
    delayed, _ = _run(robot, walk, [World(delay_ticks=2)])
    by_hand, _ = _run(robot, walk, [World()], shifted)
    assert np.array_equal(delayed.torso, by_hand.torso, equal_nan=True)


def test_a_closed_loop_gait_runs_in_worlds_and_its_nominal_one_is_the_closed_loop_engine_s(robot) -> None:
    gait = load_gait("frontal-feedback", robot)
    genome, config, task = Genome.of(gait, "limit-cycle"), EpisodeConfig(episode_s=1.5), Task.for_gait(robot, gait)

    def make(rows: np.ndarray):
        return gait_controller(robot, gait, genome, np.full((len(rows), genome.size), 0.5), config)

    plain = closed_loop(robot, make(np.array([0])), config, task)
    worlds = [World(), World(push=Push(0.5, 1.0, np.pi / 2), delay_ticks=1), World(bumps=(Box(0.1, 0.05, 0.02, 0.02, 0.01),))]
    traj = simulate(robot, worlds, config, task, controllers=make, workers=2)
    assert np.array_equal(traj.torso[0], plain.torso[0], equal_nan=True)
    for row in (1, 2):
        assert not np.array_equal(traj.torso[row], plain.torso[0], equal_nan=True)
    # pushes at other times and other masses run in one batch: each row as it runs alone
    mixed = [World(push=Push(0.3, 1.0, 0.0)), World(mass_scale=1.1, push=Push(0.6, 1.5, np.pi)), World(slope_deg=2.0)]
    together = simulate(robot, mixed, config, task, controllers=make, workers=2)
    for row, world in enumerate(mixed):
        alone = simulate(robot, [world], config, task, controllers=make, workers=1)
        assert np.array_equal(together.torso[row], alone.torso[0], equal_nan=True)
        assert together.fall_step[row] == alone.fall_step[0]
    # worlds of three model structures (no bumps, one box, a field), interleaved, each row its own
    # candidate: one batch, every row as it runs alone
    def candidates(rows: np.ndarray):
        genes = 0.4 + 0.05 * rows[:, None] * np.ones((1, genome.size))
        return gait_controller(robot, gait, genome, genes, config)

    field = BumpField(60, 0.012, seed=5)
    interleaved = [World(bumps=field), World(), World(bumps=(Box(0.1, 0.05, 0.02, 0.02, 0.01),)),
                   World(push=Push(0.4, 1.2, 1.0)), World(bumps=field, mass_scale=0.9)]
    together = simulate(robot, interleaved, config, task, controllers=candidates, workers=2)
    for row, world in enumerate(interleaved):
        alone = simulate(robot, [world], config, task, controllers=lambda _, r=row: candidates(np.array([r])), workers=1)
        assert np.array_equal(together.torso[row], alone.torso[0], equal_nan=True), row
        assert together.fall_step[row] == alone.fall_step[0]


def test_friction_mass_and_gain_scales_change_the_model(robot) -> None:
    nominal = World().model(robot)
    for name in ("geom_friction", "body_mass", "body_inertia", "actuator_gainprm", "actuator_biasprm"):
        assert np.array_equal(getattr(nominal, name), getattr(robot.blind_model, name))
    assert nominal.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_SENSOR
    model = World(friction_scale=0.6, mass_scale=1.15, servo_gain_scale=0.7).model(robot)
    assert np.allclose(model.geom_friction[:, 0], 0.6 * nominal.geom_friction[:, 0])
    assert np.array_equal(model.geom_friction[:, 1:], nominal.geom_friction[:, 1:])
    assert mujoco.mj_getTotalmass(model) == pytest.approx(1.15 * mujoco.mj_getTotalmass(nominal))
    assert np.allclose(model.actuator_gainprm[:, 0], 0.7 * nominal.actuator_gainprm[:, 0])
    assert np.allclose(model.actuator_biasprm[:, 1], -model.actuator_gainprm[:, 0])
    touch = World(mass_scale=1.1).model(robot, sensors=True)
    assert {int(t) for t in touch.sensor_type} == {int(mujoco.mjtSensor.mjSENS_TOUCH)}
    assert not touch.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_SENSOR


@pytest.mark.parametrize("degrees, uphill", [(3.0, 0.0), (2.0, np.pi / 2), (4.0, -2.0)])
def test_a_slope_tilts_gravity_by_its_angle_against_the_uphill_direction(robot, degrees, uphill) -> None:
    gravity = World(slope_deg=degrees, slope_direction_rad=uphill).model(robot).opt.gravity
    assert np.linalg.norm(gravity) == pytest.approx(9.81)
    assert np.degrees(np.arccos(-gravity[2] / np.linalg.norm(gravity))) == pytest.approx(degrees)
    assert np.arctan2(-gravity[1], -gravity[0]) == pytest.approx(uphill)  # it pulls downhill


def test_bumps_are_boxes_on_the_floor_that_the_robot_touches(robot) -> None:
    field = BumpField(30, 0.015, seed=4)
    assert field.boxes() == BumpField(30, 0.015, seed=4).boxes() != BumpField(30, 0.015, seed=5).boxes()
    model = World(bumps=field).model(robot)
    assert model.ngeom == robot.model.ngeom + 30
    floor = model.geom("floor").id
    for k, box in enumerate(field.boxes()):
        geom = model.geom(f"bump{k}")
        assert geom.pos[2] == pytest.approx(box.height / 2) and geom.size[2] == pytest.approx(box.height / 2)
        assert 0.0075 <= box.height <= 0.015 and box.x >= 0.2
        assert geom.contype == model.geom_contype[floor] and geom.conaffinity == model.geom_conaffinity[floor]


def test_a_field_around_the_start_surrounds_it_at_the_strip_s_density() -> None:
    """A walk engine's drawn field (`bump_field = "around"`): a disc of boxes on every side, clear at
    the start, as dense as the strip; the strip's drawn worlds are as before (60 boxes ahead)."""
    rng = np.random.default_rng(7)
    around = draw(rng, Ranges(bump_height_m=(0.01, 0.02), bump_field="around"), 2)[1].bumps
    strip = draw(np.random.default_rng(7), Ranges(bump_height_m=(0.01, 0.02)), 2)[1].bumps
    assert around.shape == "around" and strip.shape == "strip" and strip.count == 60
    assert around.count / around.area_m2 == pytest.approx(strip.count / strip.area_m2, rel=0.01)
    boxes = around.boxes()
    radius = np.hypot([b.x for b in boxes], [b.y for b in boxes])
    bearing = np.arctan2([b.y for b in boxes], [b.x for b in boxes])
    assert radius.min() >= around.start_m and radius.max() <= around.length_m
    assert np.histogram(bearing, bins=4, range=(-np.pi, np.pi))[0].min() > around.count / 8  # all sides
    assert all(b.x >= 0.2 for b in strip.boxes())
    with pytest.raises(ValueError, match="one of strip, around"):
        BumpField(10, 0.01, shape="ring")


def test_a_bump_field_the_robot_stops_in_front_of_is_survived_but_not_crossed() -> None:
    """max_bump_m counts a case without a fall; max_bump_crossed_m also asks for half the nominal
    distance, so a walk that stands at the field's edge from 1.5 cm on has crossed only 1 cm."""
    def row(name, group, value, distance, fell=False):
        return {"name": name, "group": group, "value": value, "direction": None, "phase": -1, "fell": fell,
                "distance_m": distance}

    rows = [row("nominal", "nominal", 0.0, 2.0), row("bump/0.5cm", "bump", 0.005, 1.9),
            row("bump/1cm", "bump", 0.01, 1.2), row("bump/1.5cm", "bump", 0.015, 0.26),
            row("bump/2cm", "bump", 0.02, 0.25)]
    s = summarise(read_result(WALK), rows, SECONDS)
    assert s["max_bump_m"] == 0.02 and s["max_bump_crossed_m"] == 0.01
    rows[2]["fell"] = True
    s = summarise(read_result(WALK), rows, SECONDS)
    assert s["max_bump_m"] == s["max_bump_crossed_m"] == 0.005


def test_robustness_json_has_the_suite_s_figures(tmp_path, capsys) -> None:
    out = tmp_path / "suite"
    assert main(["robustness", str(WALK), "--seconds", str(SECONDS), "--json", "--out", str(out)]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["total"] == len(s["cases"]) > 200 and 0 < s["survived"] < s["total"]
    assert set(s["max_push_Ns"]) == {"front", "back", "left", "right", "front-left", "front-right", "back-left",
                                     "back-right"}
    assert set(s["max_slope_deg"]) >= {"up", "down", "side"} and isinstance(s["max_bump_m"], float)
    assert 0.0 <= s["max_bump_crossed_m"] <= s["max_bump_m"]
    assert all({"name", "fell", "distance_m"} <= set(c) for c in s["cases"])
    cases = {c["name"]: c for c in s["cases"]}
    assert not cases["nominal"]["fell"] and cases["push/front/3Ns/phase0"]["fell"]
    # which way it fell: a push from behind topples it forward, one from its right to the left
    assert cases["push/front/3Ns/phase0"]["fell_to"] == "forward" and cases["push/left/3Ns/phase0"]["fell_to"] == "left"
    assert sum(s["falls_to"].values()) == sum(c["fell"] for c in s["cases"]) and cases["nominal"]["fell_to"] is None
    assert 0 < s["max_push_Ns"]["front"] < 3
    # the shipped robust gait (closed loop, evolved crouched in worlds) takes the push that fells the test walk
    assert main(["robustness", "frontal-robust", "--seconds", str(SECONDS), "--json", "--out", str(tmp_path / "r")]) == 0
    robust = json.loads(capsys.readouterr().out)
    assert not {c["name"]: c for c in robust["cases"]}["push/front/3Ns/phase0"]["fell"]
    assert robust["max_push_Ns"]["front"] > s["max_push_Ns"]["front"] and robust["survived"] > s["survived"]
    assert {p.name for p in out.iterdir()} == {"push.png", "cases.csv", "robustness.json", "lock"}
    assert (out / "cases.csv").read_text().count("\n") == s["total"] + 1
    # --case: the named ones and the nominal one, each with the whole suite's numbers, and no suite files
    some = tmp_path / "some"
    assert main(["robustness", str(WALK), "--seconds", str(SECONDS), "--json", "--case", "bump", "--out", str(some)]) == 0
    part = json.loads(capsys.readouterr().out)
    assert [c["name"] for c in part["cases"]] == ["nominal", "bump/0.5cm", "bump/1cm", "bump/1.5cm", "bump/2cm"]
    assert part["cases"] == [cases[c["name"]] for c in part["cases"]] and not some.exists()
    # gaitgen report: the suite as a section, alone or beside the run it belongs to
    run = tmp_path / "run"
    run.mkdir()
    shutil.copy(WALK, run / "best.json")
    shutil.copytree(out, run / "robustness")
    for directory in (out, run):
        assert main(["report", str(directory), "--out", str(tmp_path / "page.html")]) == 0
        page = (tmp_path / "page.html").read_text()
        assert "<h2>Robustness</h2>" in page and f"{s['survived']} of {s['total']} cases" in page
        assert f'data-key="robustness.max push front (N s)">{s["max_push_Ns"]["front"]:g}' in page
        assert f"{s['falls_to']['forward']} forward" in page and "robustness.max bump crossed (m)" in page


@pytest.mark.parametrize("argv, words", [
    (["robustness", "no-such-result.json"], "no-such-result.json not found"),
    (["robustness", str(WALK), "--seconds", "-1"], "--seconds must be > 0"),
    (["robustness", str(WALK), "--out", str(WALK)], "is not a directory"),
])
def test_robustness_bad_input_is_one_line_and_exit_2(argv, words, capsys) -> None:
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and words in captured.err and captured.err.count("\n") == 1


def test_a_second_robustness_run_into_a_locked_out_is_refused(tmp_path, capsys) -> None:
    from gaitgen.evolve.files import run_lock

    out = tmp_path / "suite"
    with run_lock(out):  # another process's run (flock: a second open file is refused in one process too)
        assert main(["robustness", str(WALK), "--seconds", str(SECONDS), "--out", str(out)]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and "in use by another gaitgen process" in captured.err and captured.err.count("\n") == 1
    assert {p.name for p in out.iterdir()} == {"lock"}  # nothing of the refused run


def test_ctrl_c_removes_the_out_a_robustness_run_created(tmp_path, monkeypatch, capsys) -> None:
    import gaitgen.checks.robustness as suite

    def interrupted(*_args, **_kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(suite, "robustness", interrupted)
    out = tmp_path / "new" / "suite"
    assert main(["robustness", str(WALK), "--out", str(out)]) == 130
    assert not out.exists()
    (tmp_path / "mine").mkdir()  # an --out that was there before the run stays
    assert main(["robustness", str(WALK), "--out", str(tmp_path / "mine")]) == 130
    assert (tmp_path / "mine").is_dir()


def test_a_generation_s_worlds_are_shared_and_drawn_from_the_seed(robot):
    from gaitgen.evolve.run import RunConfig, generation_worlds

    gait = load_gait("frontal-robust", robot)
    config = RunConfig(gait="frontal-robust", seed=5, worlds=4)
    first = generation_worlds(config, gait, 3)
    assert len(first) == 4 and first[0].physical() == World() and len(set(first)) == 4
    assert generation_worlds(config, gait, 3) == first  # every candidate, any worker, a resume: the same
    assert generation_worlds(config, gait, 4) != first  # new ones each generation
    assert generation_worlds(RunConfig(gait="frontal-robust", seed=6, worlds=4), gait, 3) != first
    # every world starts off the exact keyframe, by a draw of its own (the nominal world too)
    assert len({w.start for w in first}) == 4 and all(w.start.sigma_rad == config.start_noise_rad for w in first)
    alone = generation_worlds(RunConfig(gait="frontal", seed=5, worlds=1), gait, 3)
    assert len(alone) == 1 and alone[0].physical() == World() and alone[0].start is not None
    assert generation_worlds(RunConfig(gait="frontal", seed=5, worlds=1, start_noise_rad=0.0), gait, 3) == ()


def test_fitness_in_worlds_is_the_mean_over_them_and_the_rest_is_the_nominal_world(robot, tmp_path):
    from gaitgen.evolve.run import RunConfig, evolve
    from gaitgen.sim.evaluate import Evaluator

    gait = load_gait("frontal", robot)
    genome = Genome.of(gait, "limit-cycle")
    config = EpisodeConfig(episode_s=2.0)
    genes = np.random.default_rng(2).random((3, genome.size))
    worlds = (World(), World(friction_scale=0.7, push=Push(1.0, 1.5, 2.0)), World(slope_deg=2.0, delay_ticks=1))
    evaluator = Evaluator(robot, gait, "limit-cycle", config, 2)
    try:
        nominal = evaluator(genes)
        evaluator.worlds = worlds
        mixed = evaluator(genes)
        each = [Task.for_gait(robot, gait).score(simulate(robot, [w], config, evaluator.task,
                                                           commands=evaluator.commands(genes[i:i + 1])[0]))
                for i in range(3) for w in worlds]
        evaluator.gait = dataclasses.replace(gait, worlds_worst=2)
        two_worst = evaluator(genes)
        evaluator.gait = gait
        validated = evaluator.validate(0, 3.0)  # in the nominal world, the episode continued
        fresh = Evaluator(robot, gait, "limit-cycle", dataclasses.replace(config, episode_s=3.0), 1)
        try:
            again = fresh(genes[:1])
        finally:
            fresh.close()
    finally:
        evaluator.close()
    expected = np.array([np.mean([each[3 * i + k].fitness[0] for k in range(3)]) for i in range(3)])
    np.testing.assert_allclose(mixed.fitness, expected, rtol=0, atol=1e-12)
    worst = np.array([np.mean(sorted(each[3 * i + k].fitness[0] for k in range(3))[:2]) for i in range(3)])
    np.testing.assert_allclose(two_worst.fitness, worst, rtol=0, atol=1e-12)  # [worlds] worst = 2
    assert (two_worst.fitness <= mixed.fitness + 1e-12).all() and (two_worst.fitness < mixed.fitness).any()
    assert np.array_equal(mixed.distance_m, nominal.distance_m)
    assert validated.fitness[0] == again.fitness[0]
    one, two = tmp_path / "1", tmp_path / "2"
    for out, workers in ((one, 1), (two, 2)):
        evolve(RunConfig(gait="frontal", population=4, generations=2, episode_s=1.0, validate_s=1.0, worlds=3,
                         workers=workers), out)
    assert (one / "best.json").read_text() == (two / "best.json").read_text()


def test_a_run_in_worlds_takes_its_champion_from_held_out_worlds(robot, tmp_path, capsys):
    from gaitgen.evolve.files import read_checkpoint
    from gaitgen.evolve.holdout import CANDIDATES, HOLDOUT_WORLDS, candidates, holdout_worlds
    from gaitgen.evolve.run import RunConfig, evolve, generation_worlds
    from gaitgen.sim.evaluate import Evaluator

    gait = load_gait("frontal", robot)
    held = holdout_worlds(3, gait, 1.0)
    assert len(held) == HOLDOUT_WORLDS and held[0] == World() and held == holdout_worlds(3, gait, 1.0)
    config = RunConfig(gait="frontal", population=6, generations=4, episode_s=1.0, validate_s=1.0, worlds=3, seed=3)
    assert not set(held[1:]) & {w for g in range(4) for w in generation_worlds(config, gait, g)}
    summary = evolve(config, tmp_path / "run")
    best = json.loads((tmp_path / "run" / "best.json").read_text())
    archive = read_checkpoint(tmp_path / "run" / "checkpoint")["archive"]
    chosen = candidates(archive)
    assert 0 < len(chosen) <= CANDIDATES
    evaluator = Evaluator(robot, gait, "limit-cycle", EpisodeConfig(episode_s=1.0), 2)
    try:
        evaluator.worlds = held
        scores = evaluator(np.array([a["genes"] for a in chosen])).fitness
    finally:
        evaluator.close()
    winner = chosen[int(np.argmax(scores))]
    assert best["genes"] == winner["genes"] and best["generation"] == summary["champion_generation"]
    assert best["holdout"] == {"worlds": HOLDOUT_WORLDS, "fitness": float(scores.max())}
    assert summary["holdout_fitness"] == float(scores.max())
    assert main(["report", str(tmp_path / "run"), "--out", str(tmp_path / "page.html")]) == 0  # the page says so
    assert f'data-key="holdout.fitness">{scores.max():.6g}<' in (tmp_path / "page.html").read_text()
    capsys.readouterr()
    assert main(["evolve", "--out", str(tmp_path / "run"), "--resume"]) == 0  # and evolve prints it
    assert (f"champion: generation {winner['generation']}, chosen in held-out worlds (fitness {scores.max():.3f} m"
            in capsys.readouterr().out)


def test_perturbed_starts_are_a_case_group_that_finds_the_knife_edge() -> None:
    from gaitgen.checks.robustness import START_DRAWS, START_SIGMA_RAD, run_cases, suite
    from gaitgen.results import read_result

    seconds = 30.0
    outcomes = {}
    for path in (WALK, Path(__file__).parent / "data" / "knife-edge-frontal.json"):
        result = read_result(path)
        starts = [c for c in suite(result, seconds) if c.group == "start"]
        assert len(starts) == len(START_SIGMA_RAD) * START_DRAWS
        assert sum(c.world.warm_start for c in starts) == len(START_SIGMA_RAD)
        outcomes[path.name] = [r["fell"] for r in run_cases(result, starts, seconds)[0]]
    assert not any(outcomes[WALK.name])
    assert sum(outcomes["knife-edge-frontal.json"]) >= 3
