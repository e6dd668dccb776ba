"""The vector environment's throughput, as a ratio against the open-loop engine in the same process.

`gaitgen bench` measures every figure against a baseline run alongside it (the machine's speed
drifts by tens of percent between seconds): here the baseline is the open-loop engine on the same
gait at mid-range genes (`bench.closed_loop`'s baseline: a population of that size, 2 threads,
the CPG made a chunk ahead while the physics runs), the vector environment is driven by a random
policy (uniform actions; its robots fall and restart) or, `policy="stand"`, by zero actions (the
stand pose held, or the result's walk unmodulated), and the figure is the median of per-round
ratios of physics steps per second. `benchmarks/vector_env_physics.py` says where the time goes.
"""

from __future__ import annotations

import time

import numpy as np

from gaitgen.control.gait import GaitController, command_chunks
from gaitgen.control.timeline import EpisodeConfig
from gaitgen.envs.vector import WalkVectorEnv
from gaitgen.gaits import Genome, load_gait
from gaitgen.robots import load
from gaitgen.sim.engine import Engine
from gaitgen.sim.task import Task


def _open_loop_steps_per_s(engine: Engine, gait_name: str, population: int, config: EpisodeConfig) -> float:
    robot = engine.robot
    gait = load_gait(gait_name, robot)
    genome, task, ids = Genome.of(gait, "limit-cycle"), Task.for_gait(robot, gait), robot.joint_ids(gait.joints)
    controller = GaitController(robot, ids, genome.cpg(np.full((population, genome.size), 0.5)), config)
    start = time.perf_counter()
    traj = engine.simulate(command_chunks(robot, controller, config), config, task, population=population)
    return traj.steps_simulated / (time.perf_counter() - start)


POLICIES = ("random", "stand")


def policy_actions(envs: WalkVectorEnv, policy: str, ticks: int, seed: int) -> list[np.ndarray]:
    """`ticks` batches of actions: uniform draws (seeded) or zeros."""
    if policy not in POLICIES:
        raise ValueError(f"policy must be one of {', '.join(POLICIES)}, got {policy!r}")
    envs.action_space.seed(seed)
    if policy == "stand":
        return [np.zeros(envs.action_space.shape, dtype=envs.action_space.dtype)] * ticks
    return [envs.action_space.sample() for _ in range(ticks)]


def _vector_steps_per_s(envs: WalkVectorEnv, ticks: int, seed: int, policy: str = "random") -> tuple[float, float]:
    """Physics steps and sub-environment steps per second of `ticks` vector steps under the policy."""
    envs.reset(seed=seed)
    actions = policy_actions(envs, policy, ticks, seed)  # drawn first: the policy's cost is not the env's
    before = envs.steps_simulated
    start = time.perf_counter()
    for action in actions:
        envs.step(action)
    elapsed = time.perf_counter() - start
    return (envs.steps_simulated - before) / elapsed, ticks * envs.num_envs / elapsed


def vector_env_throughput(robot: str = "nao-h25", gait: str = "frontal", action: str = "joints", num_envs: int = 64,
                          seconds: float = 10.0, rounds: int = 3, threads: int = 2, policy: str = "random") -> dict:
    """`WalkVectorEnv` of `num_envs` robots under a policy (`POLICIES`) against the open-loop engine on as
    many robots and `threads` threads, `seconds` of episode a round (after the settle), alternating
    round after round: steps per second of each and their ratio (the median of the rounds')."""
    config = EpisodeConfig(episode_s=seconds)
    model = load(robot)
    ticks = config.ticks(model)
    envs = WalkVectorEnv(num_envs, robot=robot, gait=gait, action=action, episode_s=seconds, threads=threads)
    engine = Engine(model, threads)
    vector, env_steps, open_loop = [], [], []
    try:
        for k in range(rounds):
            open_loop.append(_open_loop_steps_per_s(engine, gait, num_envs, config))
            physics, steps = _vector_steps_per_s(envs, ticks, seed=k, policy=policy)
            vector.append(physics)
            env_steps.append(steps)
    finally:
        engine.close()
        envs.close()
    ratios = np.array(vector) / np.array(open_loop)
    return {"num_envs": num_envs, "action": action, "policy": policy, "gait": gait, "threads": threads,
            "rounds": rounds,
            "vector_env_steps_per_s": float(np.median(vector)), "env_steps_per_s": float(np.median(env_steps)),
            "open_loop_steps_per_s": float(np.median(open_loop)), "vector_env_over_open_loop": float(np.median(ratios))}
