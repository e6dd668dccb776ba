"""Closed-loop gaits: the batched closed loop equals the per-step reference; feedback pathways act
through their sensors and gains and do nothing at gain 0."""

from __future__ import annotations

import numpy as np
import pytest

from gaitgen.control.feedback import GaitFeedback
from gaitgen.control.gait import GaitController
from gaitgen.control.timeline import EpisodeConfig
from gaitgen.gaits import Genome, load_gait
from gaitgen.sensing.keys import fsr_key, inertial_key
from gaitgen.sensing.state import state_keys
from gaitgen.sim.engine import closed_loop, run_per_step
from gaitgen.sim.task import Task

TICK_CHUNKS = EpisodeConfig(episode_s=1.5, settle_s=0.5, chunk_s=0.01)


@pytest.fixture(scope="module")
def gait(robot):
    return load_gait("frontal-feedback", robot)


def _gait(robot, gait, genome: Genome, params: dict[str, np.ndarray], config) -> GaitController:
    """The gait's controller of these parameters, its reflexes reading every key the closed loop reads."""
    keys = state_keys(robot)
    return GaitController(robot, robot.joint_ids(gait.joints), genome.build(params), config,
                          GaitFeedback(gait, params, robot, keys), keys)


def _params(genome: Genome, population: int, **fixed: float) -> dict[str, np.ndarray]:
    params = genome.decode(np.random.default_rng(5).random((population, genome.size)))
    return {**params, **{name: np.full(population, value) for name, value in fixed.items()}}


def test_the_batched_closed_loop_equals_the_per_step_reference(robot, gait):
    genome = Genome.of(gait, "limit-cycle")
    params = _params(genome, 3)
    task, ids = Task.for_gait(robot, gait), robot.joint_ids(gait.joints)
    batched = closed_loop(robot, _gait(robot, gait, genome, params, TICK_CHUNKS), TICK_CHUNKS, task, workers=2)
    stepped = run_per_step(robot, _gait(robot, gait, genome, params, TICK_CHUNKS), TICK_CHUNKS, task)
    assert np.array_equal(batched.fall_step, stepped.fall_step)
    assert np.array_equal(np.nan_to_num(batched.torso), np.nan_to_num(stepped.torso))
    one = {name: value[:1] for name, value in params.items()}  # one candidate runs stepped: the same numbers
    alone = closed_loop(robot, _gait(robot, gait, genome, one, TICK_CHUNKS), TICK_CHUNKS, task)
    assert np.array_equal(np.nan_to_num(alone.torso[0]), np.nan_to_num(batched.torso[0]))
    # and the feedback matters: without it the same CPGs walk otherwise
    plain = closed_loop(robot, GaitController(robot, ids, genome.build(params), TICK_CHUNKS), TICK_CHUNKS, task, workers=2)
    assert not np.array_equal(np.nan_to_num(plain.torso), np.nan_to_num(batched.torso))


def test_checking_ten_ticks_at_once_stores_what_checking_each_tick_does(robot, gait, monkeypatch):
    import gaitgen.sim.engine as engine

    genome = Genome.of(gait, "limit-cycle")
    params = _params(genome, 6)
    task = Task.for_gait(robot, gait)
    config = EpisodeConfig(episode_s=2.5, settle_s=0.5)

    def run():
        return closed_loop(robot, _gait(robot, gait, genome, params, config), config, task, workers=2)

    gathered = run()
    monkeypatch.setattr(engine, "CHECK_TICKS", 1)
    each = run()
    assert (each.fall_step >= 0).any() and (each.fall_step < 0).any()  # some fell between two checks, some walked
    assert np.array_equal(gathered.fall_step, each.fall_step)
    assert np.array_equal(np.nan_to_num(gathered.torso, nan=7.0), np.nan_to_num(each.torso, nan=7.0))
    assert np.array_equal(gathered.power, each.power)
    assert gathered.steps_simulated >= each.steps_simulated  # a fallen robot ran on to the tenth tick


def test_a_reflex_follows_its_sensor_and_its_gain(robot, gait):
    genome = Genome.of(gait, "limit-cycle")
    keys = state_keys(robot)
    gyro = keys.index(inertial_key("GyroscopeY"))
    cpg = genome.build(_params(genome, 2))
    values = np.zeros((2, len(keys)))
    values[:, keys.index(fsr_key("LFoot", "TotalWeight"))] = values[:, keys.index(fsr_key("RFoot", "TotalWeight"))] = 2.6
    on = GaitFeedback(gait, _params(genome, 2, **{"feedback.reflex0.gain": 0.1}), robot, keys)
    off = GaitFeedback(gait, _params(genome, 2, **{"feedback.reflex0.gain": 0.0}), robot, keys)
    ankles = robot.joint_ids(["LAnklePitch", "RAnklePitch"])
    _, still = on(values, cpg)
    assert np.abs(still[:, ankles]).max() == 0.0  # no pitch rate, no correction
    values[:, gyro] = 1.0
    for _ in range(50):  # past the low-pass filter's rise
        _, moving = on(values, cpg)
        _, ignored = off(values, cpg)
    np.testing.assert_allclose(moving[:, ankles], 0.1, rtol=1e-3)
    assert np.abs(ignored[:, ankles]).max() == 0.0


def test_a_heel_strike_pulls_the_phase_only_with_a_gain(robot, gait):
    genome = Genome.of(gait, "limit-cycle")
    keys = state_keys(robot)
    left, right = keys.index(fsr_key("LFoot", "TotalWeight")), keys.index(fsr_key("RFoot", "TotalWeight"))
    cpg = genome.build(_params(genome, 2))
    values = np.zeros((2, len(keys)))
    for gain, expect_pull in ((0.8, True), (0.0, False)):
        feedback = GaitFeedback(gait, _params(genome, 2, **{"feedback.contact.gain": gain}), robot, keys)
        values[:, left], values[:, right] = 1.0, 4.0  # on the right foot
        s, _ = feedback(values, cpg)
        assert np.abs(s).max() == 0.0  # no strike yet
        values[:, left], values[:, right] = 4.0, 1.0  # the weight shifts onto the left foot: a strike
        s, _ = feedback(values, cpg)
        assert (np.abs(s).max() > 0) == expect_pull
