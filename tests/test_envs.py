"""gaitgen.envs: the Gymnasium environment and the native vector environment.

The claims checked: Gymnasium's own checker passes; an episode's rewards add up to the Task's
fitness of the same servo commands run again through gaitgen's closed loop (in worlds too); a
zero "cpg" action is the evolved walk, its replay exactly; the vector environment restarts a
finished robot on the next step, and a restarted robot walks exactly as a fresh environment;
the same seed gives the same observations.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

gym = pytest.importorskip("gymnasium", reason="the environments need `pip install gaitgen[rl]`")

from gymnasium.utils.env_checker import check_env

import gaitgen.envs
from gaitgen.control.base import CommandTable
from gaitgen.envs import WalkEnv, WalkVectorEnv
from gaitgen.envs.bench import policy_actions, vector_env_throughput
from gaitgen.envs.physics import observed_model
from gaitgen.gaits import load_gait
from gaitgen.playback.replay import replay
from gaitgen.results import read_result
from gaitgen.sensing.keys import sensor_keys
from gaitgen.sim.engine import closed_loop
from gaitgen.sim.evaluate import gait_worlds
from gaitgen.sim.in_worlds import simulate
from gaitgen.sim.runner import step_row
from gaitgen.sim.state import initial_states
from gaitgen.sim.worlds import World


def _episode(env: WalkEnv, actions) -> tuple[float, np.ndarray, bool, dict]:
    """Step until the episode ends: the summed reward, each tick's servo commands, whether it fell."""
    total, commands = 0.0, []
    for action in actions:
        _, reward, terminated, truncated, info = env.step(action)
        total += reward
        commands.append(env.commands)
        if terminated or truncated:
            return total, np.array(commands), terminated, info
    raise AssertionError("the episode did not end")


def _fitness(batch, commands: np.ndarray, world=None) -> float:
    """The Task's fitness of these commands, run again through gaitgen's closed loop (one tick a chunk)."""
    if world is None:
        traj = closed_loop(batch.robot, CommandTable(commands), batch.config, batch.task)
    else:
        traj = simulate(batch.robot, [world], batch.config, batch.task, controllers=lambda rows: CommandTable(commands))
    return float(batch.task.score(traj).fitness[0])


@pytest.mark.parametrize("env_id", sorted(gaitgen.envs.IDS))
def test_gymnasium_checker_passes(env_id: str) -> None:
    env = gym.make(env_id).unwrapped
    check_env(env)
    assert env.observation_keys[: len(sensor_keys(env.batch.robot))] == sensor_keys(env.batch.robot)
    assert env.observation_space.shape == (len(env.observation_keys),)
    env.close()


def test_make_vec_gives_the_native_vector_env() -> None:
    envs = gym.make_vec("gaitgen/WalkCPG-v0", num_envs=2)
    assert isinstance(envs, WalkVectorEnv) and envs.num_envs == 2
    assert envs.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    assert envs.single_action_space.shape == (1 + 2 * len(envs.batch.gait.joints),)
    envs.close()


@pytest.mark.parametrize("gait, action, scale, seconds, falls", [
    ("frontal", "joints", 1.0, 3.0, True),  # the fall keeps its share of the progress
    ("turn-left", "joints", 1.0, 3.0, True),  # scored on the heading change
    ("lateral-left", "cpg", 0.3, 2.0, False),  # walks to the end: truncated
])
def test_an_episodes_rewards_add_up_to_the_task_fitness(gait: str, action: str, scale: float, seconds: float,
                                                        falls: bool) -> None:
    env = WalkEnv(gait=gait, action=action, episode_s=seconds)
    env.reset(seed=1)
    rng = np.random.default_rng(3)
    bias = rng.uniform(-1, 1, env.action_space.shape) * scale
    total, commands, fell, info = _episode(env, (bias + 0.1 * rng.normal(size=bias.shape) for _ in range(10**6)))
    assert fell == falls
    fitness = _fitness(env.batch, commands)
    assert total == pytest.approx(fitness, rel=1e-9, abs=1e-12)
    assert info["fitness"] == pytest.approx(fitness, rel=1e-9, abs=1e-12)


def test_zero_cpg_action_is_the_results_replay() -> None:
    """Bit for bit: an open-loop result on the open-loop engine's warm starts (cold_start_s=1), a
    closed-loop one on the closed loop's (every tick), single and vector."""
    seconds = 4.0
    for name, cold in (("frontal", 1.0), ("frontal-feedback", None)):
        env = WalkEnv(gait=name, action="cpg", episode_s=seconds, cold_start_s=cold)
        env.reset(seed=0)
        zero = np.zeros(env.action_space.shape)
        total, _, fell, _ = _episode(env, (zero for _ in range(10**6)))
        metrics, _ = replay(read_result(name), seconds)
        assert not fell and total == pytest.approx(float(metrics.fitness[0]), rel=1e-12)
    envs = WalkVectorEnv(2, gait="frontal-feedback", action="cpg", episode_s=seconds)
    envs.reset(seed=0)
    returns = np.zeros(2)
    for _ in range(envs.batch.ticks_per_episode):
        _, rewards, terminated, truncated, info = envs.step(np.zeros((2, envs.single_action_space.shape[0])))
        returns += rewards
    assert truncated.all() and not terminated.any()
    assert returns == pytest.approx([total, total], rel=1e-12)
    assert info["fitness"] == pytest.approx([total, total], rel=1e-12)
    envs.close()


def test_vector_env_restarts_on_the_next_step_and_scores_every_episode() -> None:
    envs = WalkVectorEnv(3, action="joints", episode_s=1.0)  # some fall before its end, some not
    first, _ = envs.reset(seed=5)
    rng = np.random.default_rng(0)
    bias = rng.uniform(-1, 1, (3, envs.single_action_space.shape[0]))  # each robot leaning its own way
    actions = np.clip(bias + 0.2 * rng.normal(size=(450, *bias.shape)), -1, 1)
    ended, returns = np.zeros(3, dtype=bool), np.zeros(3)
    commands: list[list[np.ndarray]] = [[] for _ in range(3)]
    episodes = []
    for action in actions:
        obs, rewards, terminated, truncated, _ = envs.step(action)
        for i in np.flatnonzero(ended):  # NEXT_STEP: a reset, its action ignored
            assert rewards[i] == 0.0 and not terminated[i] and not truncated[i]
            assert np.array_equal(obs[i], first[i])  # the stand keyframe's first readings
            returns[i], commands[i] = 0.0, []
        for i in np.flatnonzero(~ended):
            returns[i] += rewards[i]
            commands[i].append(envs.commands[i])
            if terminated[i] or truncated[i]:
                episodes.append((returns[i], np.array(commands[i]), bool(terminated[i])))
        ended = terminated | truncated
    assert len(episodes) >= 6 and {fell for *_, fell in episodes} == {True, False}  # falls and truncations
    for total, episode_commands, _ in episodes[:6]:
        assert total == pytest.approx(_fitness(envs.batch, episode_commands), rel=1e-9, abs=1e-12)
    envs.close()


def test_rewards_add_up_in_randomised_worlds() -> None:
    """Pushes, delays, bumps, scaled physics and perturbed starts, against `sim.in_worlds.simulate`."""
    env = WalkEnv(gait="frontal-robust", action="cpg", worlds=3, episode_s=2.0, start_noise_rad=1e-3)
    random = 0
    for seed in range(3):
        env.reset(seed=seed)
        world = env.batch.row_worlds[0]
        random += world.physical() != World()
        total, commands, _, _ = _episode(env, (np.full(env.action_space.shape, 0.1) for _ in range(10**6)))
        assert total == pytest.approx(_fitness(env.batch, commands, world), rel=1e-9, abs=1e-12)
    assert random  # at least one episode off the nominal floor
    envs = WalkVectorEnv(4, gait="frontal-robust", action="cpg", worlds=3, episode_s=1.5, start_noise_rad=1e-3)
    envs.reset(seed=3)
    worlds = list(envs.batch.row_worlds)
    assert len({len(world.boxes()) for world in worlds}) == 2  # flat and bumpy: two rollout calls a tick
    actions = np.full((4, envs.single_action_space.shape[0]), 0.1)
    returns, commands, ended = np.zeros(4), [], np.zeros(4, dtype=bool)
    while not ended.all():  # every robot's first episode
        _, rewards, terminated, truncated, _ = envs.step(actions)
        returns += np.where(ended, 0.0, rewards)
        commands.append(envs.commands)
        ended |= terminated | truncated
    for i, world in enumerate(worlds):
        episode = np.array(commands)[:, i][: envs.batch.ticks_per_episode]
        assert returns[i] == pytest.approx(_fitness(envs.batch, episode, world), rel=1e-9, abs=1e-12)
    envs.close()


def test_a_restarted_robot_walks_as_a_fresh_environment() -> None:
    """Its CPG, reflex filters and shaper start again while the other robots walk on."""
    rng = np.random.default_rng(1)
    fresh = WalkEnv(gait="frontal-feedback", action="cpg", episode_s=0.5)
    size = fresh.action_space.shape[0]
    later = rng.uniform(-0.3, 0.3, (100, size))
    reference = [fresh.reset(seed=0)[0]] + [fresh.step(a)[0] for a in later]
    envs = WalkVectorEnv(2, gait="frontal-feedback", action="cpg", episode_s=0.5)
    envs.reset(seed=0)
    actions, ended = np.zeros((2, size)), False
    while not ended:  # robot 0 acts at random until its episode ends
        actions[0] = rng.uniform(-0.5, 0.5, size)
        _, _, terminated, truncated, _ = envs.step(actions)
        ended = terminated[0] or truncated[0]
    observed = [envs.step(actions)[0][0]]  # its restart
    for action in later:
        actions[0], actions[1] = action, rng.uniform(-0.2, 0.2, size)
        observed.append(envs.step(actions)[0][0])
    assert all(np.array_equal(a, b) for a, b in zip(observed, reference))
    envs.close()


def test_same_seed_same_observations_and_sub_env_zero_is_the_single_env() -> None:
    actions = np.random.default_rng(2).uniform(-0.5, 0.5, (120, 2, 6))

    def run(seed: int) -> list[np.ndarray]:
        envs = WalkVectorEnv(2, action="joints", episode_s=0.5, start_noise_rad=1e-3)
        out = [envs.reset(seed=seed)[0]] + [envs.step(a)[0] for a in actions]
        envs.close()
        return out

    one, again, other = run(7), run(7), run(8)
    assert all(np.array_equal(a, b) for a, b in zip(one, again))
    assert not np.array_equal(one[0], other[0])
    env = WalkEnv(action="joints", episode_s=0.5, start_noise_rad=1e-3)
    single, done = [env.reset(seed=7)[0]], False
    for a in actions:
        if done:
            single.append(env.reset()[0])
            done = False
        else:
            obs, _, terminated, truncated, _ = env.step(a[0])
            single.append(obs)
            done = terminated or truncated
    assert all(np.array_equal(a[0], b) for a, b in zip(one, single))


def test_observed_model_is_the_worlds_physics(robot) -> None:
    """The env's model keeps the accelerometer beside the touch sensors; the physics is the world's."""
    for world in gait_worlds(load_gait("frontal-robust", robot), 10.0, 2, [7]):
        runs = []
        for model in (world.model(robot, sensors=True), observed_model(robot, world)):
            data = mujoco.MjData(model)
            mujoco.mj_setState(model, data, initial_states(robot, 1)[0], mujoco.mjtState.mjSTATE_FULLPHYSICS)
            states = np.empty((20, mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS)))
            step_row(model, data, np.tile(robot.stand_ctrl + 0.05, (20, 1)), states, cold_every=2)
            runs.append(states)
        assert np.array_equal(runs[0], runs[1])


def test_throughput_benchmark_reports_its_ratio() -> None:
    figures = vector_env_throughput(num_envs=2, seconds=0.2, rounds=1)
    assert figures["vector_env_over_open_loop"] > 0 and figures["vector_env_steps_per_s"] > 0
    assert figures["policy"] == "random"


def test_the_benchmark_policies_draw_seeded_actions_or_hold_the_stand() -> None:
    envs = WalkVectorEnv(2, episode_s=0.2)
    try:
        first, again = (policy_actions(envs, "random", 3, seed=5) for _ in range(2))
        assert all(np.array_equal(a, b) for a, b in zip(first, again)) and not np.array_equal(first[0], first[1])
        assert all(envs.action_space.contains(a) for a in first)
        stand = policy_actions(envs, "stand", 3, seed=5)
        assert len(stand) == 3 and not np.any(stand[0]) and envs.action_space.contains(stand[0])
        with pytest.raises(ValueError, match="policy must be one of random, stand"):
            policy_actions(envs, "greedy", 3, seed=5)
    finally:
        envs.close()


def test_the_league_robot_is_an_environment_too() -> None:
    """The T1: Gymnasium's checker passes for both action spaces; "cpg" modulates its own shipped walk."""
    for action in ("joints", "cpg"):
        env = WalkEnv(robot="t1", action=action, episode_s=1.0)
        check_env(env, skip_render_check=True)
        env.reset(seed=0)
        total, _, fell, _ = _episode(env, (np.zeros(env.action_space.shape) for _ in range(10**6)))
        assert not fell and (total > 0.1 if action == "cpg" else abs(total) < 0.01)  # walks (0.16 m) / stands
        assert env.batch.result is None or env.batch.result.name == "t1-frontal"
        env.close()


@pytest.mark.parametrize("scale, falls", [(0.05, False), (1.0, True)])
def test_the_walk_engines_task_pays_its_tracking_fitness(scale: float, falls: bool) -> None:
    """A walk engine's environment: each episode its own command schedule, the command observed, and
    the rewards adding up to the Task's tracking fitness of the same commands on the same schedule."""
    from gaitgen.envs.batch import COMMAND_KEYS

    check_env(WalkEnv(gait="walk", episode_s=1.0), skip_render_check=True)
    env = WalkEnv(gait="walk", action="joints", episode_s=8.0)
    obs, _ = env.reset(seed=4)
    assert env.observation_keys[-3:] == COMMAND_KEYS
    schedule = env.batch.score.schedules[0]
    assert len(schedule) >= 2 and np.allclose(obs[-3:], schedule[0][1:], atol=1e-6)
    rng = np.random.default_rng(5)
    bias = rng.uniform(-1, 1, env.action_space.shape) * scale
    total, commands, fell, info = _episode(env, (bias + 0.02 * rng.normal(size=bias.shape) for _ in range(10**6)))
    assert fell == falls
    traj = closed_loop(env.batch.robot, CommandTable(commands), env.batch.config, env.batch.task)
    fitness = float(env.batch.task.score(traj, schedule).fitness[0])
    assert total == pytest.approx(fitness, rel=1e-9, abs=1e-12) and info["fitness"] == pytest.approx(fitness)
    assert falls or fitness != 0.0  # windows closed and were scored
    env.reset(seed=5)
    assert env.batch.score.schedules[0] != schedule  # a new schedule each seeded episode
    with pytest.raises(ValueError, match="limit-cycle"):
        WalkEnv(gait="walk", action="cpg")
    env.close()


def test_the_walk_engines_targets_as_actions_track_their_schedule() -> None:
    """The shipped walk engine's joint targets on the environment's schedule, given as "joints" actions:
    the robot tracks it, and the return is the Task's tracking fitness of the same commands."""
    import dataclasses

    scale = 1.0  # the engine bends its knees 0.62 rad past the stand pose: beyond the default 0.5's reach
    env = WalkEnv(gait="walk", action="joints", episode_s=8.0, joint_scale_rad=scale)
    env.reset(seed=4)
    robot, schedule = env.batch.robot, env.batch.score.schedules[0]
    config = dataclasses.replace(env.batch.config, commands=schedule)

    class Recorded:  # the engine's commands, tick by tick
        def __init__(self, inner) -> None:
            self.inner, self.rows, self.keys, self.sent = inner, inner.rows, inner.keys, []

        def __call__(self, tick, readings):
            command = self.inner(tick, readings)
            self.sent.append(command[0].copy())
            return command

        def stop(self) -> float:
            return self.inner.stop()

    engine = Recorded(read_result("walk").controller(robot, config))
    closed_loop(robot, engine, config, env.batch.task)
    joints = robot.joint_ids(env.batch.gait.joints)
    actions = (np.array(engine.sent)[:, joints] - robot.stand_ctrl[joints]) / scale
    assert 0.5 < np.abs(actions).max() < 1.0  # every target within the action space's reach, not the default's
    total, commands, fell, _ = _episode(env, iter(actions))
    traj = closed_loop(robot, CommandTable(commands), env.batch.config, env.batch.task)
    fitness = float(env.batch.task.score(traj, schedule).fitness[0])
    assert not fell and fitness > 0.3 and total == pytest.approx(fitness, rel=1e-9, abs=1e-12)
    env.close()


def test_a_joint_scale_that_moves_nothing_is_refused_naming_it() -> None:
    with pytest.raises(ValueError, match="joint_scale_rad"):
        WalkEnv(joint_scale_rad=0.0)
