"""Perturbed starts: a champion that lives on one numerical trajectory is found and passed over.

tests/data/t1-fast-frontal.json is a real result too: the T1's walk as shipped before champions were
checked for straightness and stopping (0.483 m/s; it falls forward from every soft stop).
tests/data/knife-edge-frontal.json is a real result: `gaitgen evolve frontal --seed 21` as it was
shipped before champions were checked from perturbed starts (MuJoCo 4.0.1); it walks 30 s from the
exact stand keyframe and falls from most starts 1e-4 rad away.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import mujoco
import numpy as np

from gaitgen.cli import main
from gaitgen.evolve.champion import STOP_STAND_S, STOP_WALKS_S, champion, checker
from gaitgen.results import read_result
from gaitgen.sim.evaluate import Evaluator
from gaitgen.sim.in_worlds import simulate
from gaitgen.sim.state import Start, initial_states
from gaitgen.sim.trials import passed, summary, trial_worlds
from gaitgen.sim.worlds import World

DATA = Path(__file__).parent / "data"
KNIFE = DATA / "knife-edge-frontal.json"
WALK = DATA / "frontal-walk.json"
FAST_T1 = DATA / "t1-fast-frontal.json"


def test_a_start_moves_the_joint_angles_only_and_by_its_own_draw(robot) -> None:
    plain = initial_states(robot, 1)[0]
    a, b = (initial_states(robot, 1, [Start(1e-4, (0, k))])[0] for k in (0, 1))
    hinges = 1 + np.array([robot.model.joint(j.name).qposadr[0] for j in robot.biped.hinges])
    others = np.setdiff1d(np.arange(plain.size), hinges)
    assert np.array_equal(a[others], plain[others])
    moved = a[hinges] - plain[hinges]
    assert 0 < np.abs(moved).max() < 1e-3 and np.abs(moved).min() > 0
    assert not np.array_equal(a, b)
    assert np.array_equal(a, initial_states(robot, 1, [Start(1e-4, (0, 0))])[0])  # same key, same start


def test_a_kept_warm_start_is_a_plain_mujoco_loop(robot) -> None:
    result = read_result(WALK)
    config = result.episode(1.5)
    commands = result.commands(robot, config)
    traj = simulate(robot, [World(warm_start=True), World()], config, result.task(robot), commands=commands,
                    keep_qpos=True)
    model, data = robot.blind_model, mujoco.MjData(robot.blind_model)
    mujoco.mj_setState(model, data, initial_states(robot, 1)[0], mujoco.mjtState.mjSTATE_FULLPHYSICS)
    for command in commands:
        data.ctrl[:] = command
        for _ in range(robot.control_substeps):
            mujoco.mj_step(model, data)
    last = len(commands) * robot.control_substeps - 1
    assert np.array_equal(traj.qpos[0, last], data.qpos)  # bit for bit
    assert not np.array_equal(traj.qpos[0, last], traj.qpos[1, last])  # cold chunks give other numbers


def test_trials_find_the_knife_edge_and_pass_a_walk(robot) -> None:
    knife, walk = read_result(KNIFE), read_result(WALK)
    for result, expect in ((knife, False), (walk, True)):
        evaluator = Evaluator(robot, result.gait, result.oscillator, result.episode(30), workers=2)
        try:
            nominal = evaluator.nominal(result.genes, 30.0)
            trials = summary(evaluator.trials(result.genes, 30.0, 4, [21, 0]))
        finally:
            evaluator.close()
        assert not nominal.fell[0]  # both walk 30 s from the exact keyframe
        assert passed(trials) is expect, trials
        assert trials["trials"] == 4 and trials["speed_min_mps"] <= trials["speed_median_mps"]


def test_the_champion_is_the_best_entry_that_survives_its_trials(robot) -> None:
    knife, walk = read_result(KNIFE), read_result(WALK)
    evaluator = Evaluator(robot, knife.gait, knife.oscillator, knife.episode(10), workers=2)

    def entry(result, generation: int, seconds: float) -> dict:
        return {"generation": generation, "genes": result.genes.tolist(), "metrics": result.data["metrics"],
                "validation": evaluator.nominal(result.genes, seconds).row(0)}

    try:  # the walk's entry validated over a shorter episode, so that the knife edge ranks first
        archive = [entry(walk, 0, 10.0), entry(knife, 1, 30.0)]
        assert archive[1]["validation"]["fitness"] > archive[0]["validation"]["fitness"]  # the knife ranks first
        assert champion(archive)["generation"] == 1  # unchecked, it would be the champion
        check = checker(evaluator, 21, 30.0, final=False)
        chosen = champion(archive, check)
        assert chosen["generation"] == 0 and passed(chosen["trials"]) and not passed(archive[1]["trials"])
    finally:
        evaluator.close()


def test_a_gait_that_asks_for_a_straight_walk_refuses_a_champion_that_strays(robot) -> None:
    walk = read_result(WALK)
    evaluator = Evaluator(robot, walk.gait, walk.oscillator, walk.episode(10), workers=2)
    try:
        entry = {"generation": 0, "genes": walk.genes.tolist(), "metrics": walk.data["metrics"],
                 "validation": evaluator.nominal(walk.genes, 10.0).row(0)}
        assert checker(evaluator, 21, 10.0, final=False)(entry)  # no share asked: it passes
        share = entry["nominal"]["drift_m"] / entry["nominal"]["distance_m"]
        assert 0 < share < 0.5
        for asked, passes in ((2 * share, True), (share / 2, False)):
            gait = dataclasses.replace(walk.gait, max_drift_share=asked)
            assert checker(evaluator, 21, 10.0, False, gait)(entry) is passes
    finally:
        evaluator.close()


def test_a_gait_that_must_stop_refuses_a_champion_that_falls_when_it_stops(robot) -> None:
    for result, stands in ((read_result(WALK), True), (read_result(FAST_T1), False)):
        evaluator = Evaluator(result.robot, result.gait, result.oscillator, result.episode(10), workers=2)
        try:
            entry = {"generation": 0, "genes": result.genes.tolist(), "metrics": result.data["metrics"],
                     "validation": evaluator.nominal(result.genes, 10.0).row(0)}
            assert not entry["validation"]["fell"]  # both walk
            gait = dataclasses.replace(result.gait, must_stop=True)
            assert checker(evaluator, 21, 10.0, False, gait)(entry) is stands
            falls = entry["stops"]["fall_time_s"]
            assert len(falls) == len(STOP_WALKS_S) and entry["stops"]["stood"] is stands
            if not stands:  # each copy fell after its own stop began, not before
                assert all(w < f < w + STOP_STAND_S for w, f in zip(STOP_WALKS_S, falls))
        finally:
            evaluator.close()


def test_trials_do_not_depend_on_the_workers(robot) -> None:
    result = read_result(WALK)
    rows = []
    for workers in (1, 2):
        evaluator = Evaluator(robot, result.gait, result.oscillator, result.episode(3), workers=workers)
        try:
            rows.append(summary(evaluator.trials(result.genes, 3.0, 3, [5])))
        finally:
            evaluator.close()
    assert rows[0] == rows[1]


def test_trial_worlds_are_drawn_apart_and_the_last_keeps_the_warm_start() -> None:
    worlds = trial_worlds(4, [7, 3])
    assert [w.warm_start for w in worlds] == [False, False, False, True]
    assert len({w.start for w in worlds}) == 4 and all(w.physical() == World() for w in worlds)


def test_replay_trials_reports_survived_and_speed_median_and_minimum(capsys) -> None:
    assert main(["replay", str(KNIFE), "--seconds", "30", "--trials", "4", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["trials"] == 4 and out["survived"] < 4 and not out["fell"]
    assert out["speed_min_mps"] <= out["speed_median_mps"]
    assert main(["replay", str(KNIFE), "--trials", "0"]) == 2
    assert "--trials" in capsys.readouterr().err


def test_a_validation_continues_its_generation_s_perturbed_start_as_a_fresh_run_would(robot) -> None:
    result = read_result(WALK)
    evaluator = Evaluator(robot, result.gait, result.oscillator, result.episode(2.0), workers=2)
    try:
        world = trial_worlds(1, [3], warm_last=False)[0]
        evaluator.worlds = (world,)
        genes = np.stack([result.genes, np.clip(result.genes * 0.9, 0, 1)])
        evaluator(genes)
        continued = evaluator.validate(0, 5.0)
        config = result.episode(5.0)
        fresh = evaluator.score(evaluator.in_each(genes[:1], (world,), config))
        assert continued.row(0) == fresh.row(0)
        assert continued.row(0) != evaluator.nominal(result.genes, 5.0).row(0)  # another start, other numbers
    finally:
        evaluator.close()
