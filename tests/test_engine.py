"""The evaluation engine: batched and per-step paths agree, results are repeatable, metrics are right."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import mujoco
import numpy as np
import pytest
from mujoco import rollout

from gaitgen.control.gait import GaitController, open_loop_commands
from gaitgen.control.timeline import EpisodeConfig
from gaitgen.gaits import Genome, load_gait
from gaitgen.sensing.state import touch_model
from gaitgen.sim.engine import Engine, run_per_step
from gaitgen.sim.evaluate import Evaluator
from gaitgen.sim.runner import RolloutPhysics
from gaitgen.sim.state import initial_states
from gaitgen.sim.task import FAILED_FITNESS, Task
from gaitgen.sim.threads import REBALANCE, RolloutThreads, balanced_shares, structure
from gaitgen.sim.trajectories import Trajectories
from gaitgen.sim.worlds import BumpField, World

SHORT = EpisodeConfig(episode_s=2.0, settle_s=0.5, chunk_s=0.5)


@pytest.fixture(scope="module")
def frontal(robot):
    return load_gait("frontal", robot)


def genes_for(frontal, count: int, seed: int = 3) -> np.ndarray:
    return np.random.default_rng(seed).random((count, Genome.of(frontal, "limit-cycle").size))


def test_per_step_path_equals_batched_path(robot, frontal):
    genes = genes_for(frontal, 3)
    genome = Genome.of(frontal, "limit-cycle")
    task = Task.for_gait(robot, frontal)
    ids = robot.joint_ids(frontal.joints)
    batched_cmd = open_loop_commands(robot, ids, genome.cpg(genes), SHORT)
    with Engine(robot, 2) as engine:
        batched = engine.simulate(batched_cmd, SHORT, task)
    stepped = run_per_step(robot, GaitController(robot, ids, genome.cpg(genes), SHORT), SHORT, task)
    assert np.array_equal(batched.fall_step, stepped.fall_step)
    assert np.array_equal(np.isnan(batched.torso), np.isnan(stepped.torso))
    assert np.array_equal(np.nan_to_num(batched.torso), np.nan_to_num(stepped.torso))
    a, b = task.score(batched), task.score(stepped)
    assert np.array_equal(a.fitness, b.fitness)


def test_same_genes_same_numbers_whatever_the_workers(robot, frontal):
    genes = genes_for(frontal, 6, seed=11)
    results = []
    for workers in (1, 2, 1):
        evaluator = Evaluator(robot, frontal, "limit-cycle", SHORT, workers)
        try:
            results.append(evaluator(genes))
        finally:
            evaluator.close()
    for other in results[1:]:
        assert np.array_equal(results[0].fitness, other.fitness)
        assert np.array_equal(np.nan_to_num(results[0].fall_time_s, nan=-1), np.nan_to_num(other.fall_time_s, nan=-1))


def test_fallen_candidates_are_dropped_early(robot, frontal):
    genes = genes_for(frontal, 8, seed=5)
    evaluator = Evaluator(robot, frontal, "limit-cycle", SHORT, 2)
    try:
        traj = evaluator.trajectories(genes)
    finally:
        evaluator.close()
    full = genes.shape[0] * SHORT.ticks(robot) * robot.control_substeps
    fell = traj.fall_step >= 0
    assert fell.any(), "random genes should include fallers"
    assert traj.steps_simulated < full
    for row in np.flatnonzero(fell):  # nothing recorded after the fall
        assert np.isnan(traj.torso[row, traj.fall_step[row] + 1 :]).all()


def test_bad_commands_fail_that_candidate_only(robot, frontal):
    genes = genes_for(frontal, 3)
    evaluator = Evaluator(robot, frontal, "limit-cycle", SHORT, 2)
    try:
        commands = evaluator.commands(genes)
        commands[1, 60:, :] = 1e12  # far outside anything a servo can do: clipped ctrl, but...
        commands[1, 60:, 0] = np.nan  # ...a NaN control makes MuJoCo give up on that simulation
        traj = evaluator.engine.simulate(commands, SHORT, evaluator.task)
        metrics = evaluator.score(traj)
        clean = evaluator(genes)
    finally:
        evaluator.close()
    assert metrics.failure[1] is not None and "physics" in metrics.failure[1]
    assert metrics.fitness[1] == FAILED_FITNESS
    assert metrics.failure[0] is None and metrics.failure[2] is None
    assert metrics.fitness[0] == clean.fitness[0] and metrics.fitness[2] == clean.fitness[2]


def _synthetic(speed: float, side_speed: float, yaw_rate: float, fall_at: int | None) -> Trajectories:
    dt, steps, settle = 0.01, 1100, 100
    t = (np.arange(steps) + 1) * dt
    moving = np.clip(t - settle * dt, 0, None)
    yaw = yaw_rate * moving
    torso = np.zeros((1, steps, 7))
    torso[0, :, 0] = speed * moving
    torso[0, :, 1] = side_speed * moving
    torso[0, :, 2] = 0.3 + 0.01 * np.sin(2 * np.pi * t)
    torso[0, :, 3] = np.cos(yaw / 2)
    torso[0, :, 6] = np.sin(yaw / 2)
    fall = np.array([-1 if fall_at is None else fall_at])
    if fall_at is not None:
        torso[0, fall_at + 1 :] = np.nan
    power = np.full((1, steps), 2.0)
    start = np.array([0, 0, 0.3, 1, 0, 0, 0.0])
    return Trajectories(torso, power, fall, [None], dt, settle, start=start)


def test_metrics_on_a_synthetic_walk():
    m = Task(np.array([1.0, 0.0]), mass_kg=5.0, stand_height=0.3, gravity=10.0).score(_synthetic(0.2, 0.01, 0.02, None))
    assert m.distance_m[0] == pytest.approx(2.0, rel=1e-3)
    assert m.drift_m[0] == pytest.approx(0.1, rel=1e-3)
    assert m.speed_mps[0] == pytest.approx(0.2, rel=1e-3)
    assert m.fitness[0] == pytest.approx(2.0 - 0.5 * 0.1, rel=1e-3)
    assert not m.fell[0] and np.isnan(m.fall_time_s[0]) and m.standing_s[0] == pytest.approx(10.0)
    assert m.heading_change_rad[0] == pytest.approx(0.2, abs=1e-3)
    assert m.height_oscillation_m[0] == pytest.approx(0.01 / np.sqrt(2), rel=0.02)
    assert m.energy_j[0] == pytest.approx(2.0 * 10.0, rel=0.01)
    assert m.cost_of_transport[0] == pytest.approx(20.0 / (5.0 * 10.0 * np.hypot(2.0, 0.1)), rel=0.01)


def test_metrics_of_a_fall_and_of_another_target():
    # falls 4 s into the episode, walking along -y while the target is -y
    m = Task(np.array([0.0, -1.0]), mass_kg=5.0, stand_height=0.3).score(_synthetic(0.0, -0.1, 0.0, fall_at=100 + 399))
    assert m.fell[0] and m.fall_time_s[0] == pytest.approx(4.0)
    assert m.distance_m[0] == pytest.approx(0.4, rel=1e-2)
    assert m.fitness[0] == pytest.approx(0.4 * 4.0 / 10.0, rel=1e-2)


def test_validation_continues_the_episode_with_the_numbers_of_a_fresh_run(robot):
    """Validating a generation's best continues its training episode; a run from t = 0 gives the same."""
    from gaitgen.results import read_result

    walk = read_result(Path(__file__).parent / "data" / "frontal-walk.json")
    training = EpisodeConfig(episode_s=2.0, settle_s=0.5, chunk_s=0.5)
    evaluator = Evaluator(robot, walk.gait, walk.oscillator, training, 2)
    try:
        genes = np.vstack([genes_for(walk.gait, 3, seed=9), walk.genes])
        evaluator(genes)
        steps_before = evaluator.steps_simulated
        continued = evaluator.validate(3, 4.0)
        continued_steps = evaluator.steps_simulated - steps_before
        fresh = evaluator(walk.genes[None], dataclasses.replace(training, episode_s=4.0))
    finally:
        evaluator.close()
    assert not fresh.fell[0]
    for name in ("fitness", "distance_m", "drift_m", "energy_j", "heading_change_rad", "height_oscillation_m"):
        assert getattr(continued, name)[0] == getattr(fresh, name)[0], name
    fresh_steps = (training.settle_s + 4.0) / robot.model.opt.timestep
    assert continued_steps < 0.6 * fresh_steps  # only the new part (from the last chunk start) was simulated


@pytest.mark.parametrize("threads", [1, 2, 3])
def test_a_split_rollout_gives_the_numbers_of_mujoco_s_pool(robot, threads):
    """`RolloutThreads` (the caller one of the threads) steps every row as one call on MuJoCo's pool
    does, bit for bit, whichever share a row falls in, with fewer rows than threads too."""
    model = robot.model
    for rows in (2, 5):
        state = initial_states(robot, rows)
        state[:, 1 + model.nq : 4 + model.nq] += np.linspace(-0.3, 0.3, rows)[:, None]  # each row pushed its own way
        control = robot.stand_ctrl + np.linspace(-0.2, 0.2, rows)[:, None, None] * np.ones((rows, 3, model.nu))
        expected_states, expected_sensors = rollout.rollout([model] * rows, [mujoco.MjData(model)], state, control)
        states = np.empty_like(expected_states)
        sensors = np.empty_like(expected_sensors)
        split = RolloutThreads(threads)
        try:
            for _ in range(2 * REBALANCE + 1):  # the shares follow the threads' timings: a row moves between them
                states[:], sensors[:] = np.nan, np.nan
                split.rollout([model] * rows, state, control, 3, states, sensors)
                assert np.array_equal(states, expected_states) and np.array_equal(sensors, expected_sensors)
        finally:
            split.close()
    with pytest.raises(ValueError, match="threads must be >= 1"):
        RolloutThreads(0)


@pytest.mark.parametrize("threads", [1, 2])
def test_a_split_rollout_runs_rows_of_several_model_structures_in_one_call(robot, threads):
    """Rows in worlds with and without bumps (more geoms) in one call: each row's numbers those of
    MuJoCo's pool on its own structure, whether the structures come in runs or interleaved."""
    flat = World().model(robot, sensors=True)
    bumpy = World(bumps=BumpField(60, 0.01, seed=3)).model(robot, sensors=True)
    assert structure(bumpy) != structure(flat) and bumpy.ngeom > flat.ngeom
    rows = 6
    state = initial_states(robot, rows)
    state[:, 1 + flat.nq : 4 + flat.nq] += np.linspace(-0.3, 0.3, rows)[:, None]
    control = robot.stand_ctrl + np.linspace(-0.2, 0.2, rows)[:, None, None] * np.ones((rows, 3, flat.nu))
    for bumped in (np.array([0, 0, 0, 1, 1, 1], bool), np.array([0, 1, 0, 1, 1, 0], bool)):
        models = [bumpy if b else flat for b in bumped]
        expected = np.empty((rows, 3, state.shape[1]))
        for model, where in ((flat, ~bumped), (bumpy, bumped)):
            expected[where] = rollout.rollout(model, mujoco.MjData(model), state[where], control[where])[0]
        states, sensors = np.full_like(expected, np.nan), np.empty((rows, 3, flat.nsensordata))
        split = RolloutThreads(threads)
        try:
            for _ in range(REBALANCE + 1):
                split.rollout(models, state, control, 3, states, sensors, np.array([structure(m) for m in models]))
                assert np.array_equal(states, expected)
        finally:
            split.close()


def test_the_shares_of_a_split_rollout_follow_each_thread_s_speed_and_start():
    """Every row goes to exactly one thread; a slower or later thread gets fewer, equal ones the same."""
    assert balanced_shares(64, np.array([1e-4, 1e-4]), np.zeros(2)).tolist() == [32, 32]
    slow = balanced_shares(64, np.array([1e-4, 2e-4]), np.zeros(2))
    late = balanced_shares(64, np.array([1e-4, 1e-4]), np.array([0.0, 1e-3]))
    assert slow.sum() == late.sum() == 64 and slow[1] < 32 and late[1] < 32
    for rows, per_row, delay in ((1, [1e-4] * 3, [0, 0, 0]), (3, [1e-4] * 3, [0, 1, 1]), (7, [1e-3, 1e-6, 1e-6], [0, 0, 0])):
        counts = balanced_shares(rows, np.array(per_row), np.array(delay, dtype=float))
        assert counts.sum() == rows and (counts >= 0).all(), (rows, counts)


def test_a_helper_thread_s_error_reaches_the_caller_and_the_threads_go_on(robot):
    model = robot.model
    state, control = initial_states(robot, 4), np.tile(robot.stand_ctrl, (4, 2, 1))
    states, sensors = np.empty((4, 2, state.shape[1])), np.empty((4, 2, model.nsensordata))
    split = RolloutThreads(2)
    try:
        with pytest.raises(IndexError):  # structure keys for the caller's two rows only: the helper's share has none
            split.rollout([model] * 4, state, control, 2, states, sensors, np.zeros(2, dtype=int))
        split.rollout([model] * 4, state, control, 2, states, sensors)
        assert np.isfinite(states).all()
    finally:
        split.close()
    with pytest.raises(RuntimeError, match="closed"):
        split.rollout([model] * 4, state, control, 2, states, sensors)


def test_a_closed_loop_tick_runs_on_the_calling_thread_and_reports_its_failure_at_result(robot):
    """`RolloutPhysics(per_thread=True)` (the closed loop's) steps a tick before `start` returns, on the
    caller's thread, with the numbers of the background path; a failure surfaces at `result()`."""
    model = touch_model(robot)
    state = initial_states(robot, 4)
    control = np.tile(robot.stand_ctrl, (4, 2, 1))
    inline, background = (RolloutPhysics(model, 2, sensors=True, per_thread=p) for p in (True, False))
    try:
        tick = inline.start(np.arange(4), 0, state, control)
        assert tick.done()
        expected = background.start(np.arange(4), 0, state, control).result()
        assert np.array_equal(tick.result(), expected)
        assert np.array_equal(inline.touch(np.arange(4)), background.touch(np.arange(4)))
        broken = inline.start(np.arange(4), 0, None, control)  # no state: the tick fails in Python
        with pytest.raises(AttributeError):
            broken.result()
    finally:
        inline.close()
        background.close()
