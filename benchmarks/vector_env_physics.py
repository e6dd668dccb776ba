"""Where the vector environment's time goes: inside `mujoco.rollout` or in Python, and how hard its
physics is, under a random policy and under zero actions, against `gaitgen bench`'s open-loop
baseline (the frontal gait at mid-range genes, which stands).

    python benchmarks/vector_env_physics.py [--num-envs 64] [--rounds 3] [--seconds 10] [--action joints]

For each policy it prints the throughput ratio as `gaitgen bench` computes it
(`vector_env_over_open_loop`), the share of a vector step's wall time spent inside the rollout
call, and the mean Newton iterations of a physics step (each tick's solve starts cold, as every
rollout call does; replayed on one MjData from the recorded states and commands). The baseline's
iterations are given twice: as it runs (the warm start kept within its 1 s chunks) and with the
same commands started cold every tick, so the cost of cold starts and the cost of the motion
show apart. Last, the sensors' cost: a plain rollout of standing robots, one tick a call, on the
sensor-less evaluation model against the environment's (sole touch sensors and accelerometer).
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np
from mujoco import rollout

from gaitgen.control.gait import GaitController, command_chunks
from gaitgen.control.timeline import EpisodeConfig
from gaitgen.envs.bench import POLICIES, policy_actions, vector_env_throughput
from gaitgen.envs.physics import observed_model
from gaitgen.envs.vector import WalkVectorEnv
from gaitgen.gaits import Genome, load_gait
from gaitgen.robots import load
from gaitgen.sensing.state import FULL
from gaitgen.sim.state import initial_states
from gaitgen.sim.worlds import World

ITERATION_ENVS, ITERATION_TICKS = 8, 400


def rollout_share(num_envs: int, action: str, policy: str, seconds: float) -> tuple[float, float]:
    """The share of `seconds` of vector steps' wall time spent in the rollout calls, and the physics
    steps per second inside them."""
    envs = WalkVectorEnv(num_envs, action=action, episode_s=seconds)
    physics, inside = envs.batch.physics, [0.0]
    run = physics._rollout

    def timed(*args) -> None:
        start = time.perf_counter()
        run(*args)
        inside[0] += time.perf_counter() - start

    physics._rollout = timed
    try:
        envs.reset(seed=0)
        actions = policy_actions(envs, policy, EpisodeConfig(episode_s=seconds).ticks(envs.batch.robot), seed=0)
        start, steps = time.perf_counter(), envs.steps_simulated
        for batch in actions:
            envs.step(batch)
        return inside[0] / (time.perf_counter() - start), (envs.steps_simulated - steps) / inside[0]
    finally:
        envs.close()


def _iterations(model: mujoco.MjModel, state: np.ndarray, control: np.ndarray, cold_every: int) -> list[int]:
    """Newton iterations of each step of `control` (steps, nu) from `state`, cold every `cold_every` steps."""
    data = mujoco.MjData(model)
    mujoco.mj_setState(model, data, state, FULL)
    out = []
    for s, ctrl in enumerate(control):
        if s % cold_every == 0:
            data.qacc_warmstart[:] = 0.0
        data.ctrl[:] = ctrl
        mujoco.mj_step(model, data)
        out.append(int(data.solver_niter[0]))
    return out


def env_iterations(action: str, policy: str) -> float:
    """Mean Newton iterations a step of the vector environment's ticks, replayed cold each tick."""
    envs = WalkVectorEnv(ITERATION_ENVS, action=action, threads=1)
    model, substeps = envs.batch.physics.models[0], envs.batch.robot.control_substeps
    counts: list[int] = []
    try:
        envs.reset(seed=0)
        ended = np.zeros(envs.num_envs, dtype=bool)
        for batch in policy_actions(envs, policy, ITERATION_TICKS, seed=0):
            before = envs.batch.physics.state.copy()
            _, _, terminated, truncated, _ = envs.step(batch)
            for row in np.flatnonzero(~ended):  # the rows this step simulated (the others restarted)
                control = np.repeat(envs.batch.commands[row][None], substeps, axis=0)
                counts += _iterations(model, before[row], control, cold_every=substeps)
            ended = terminated | truncated
    finally:
        envs.close()
    return float(np.mean(counts))


def baseline_iterations(seconds: float) -> tuple[float, float]:
    """The open-loop baseline's mean Newton iterations: as it runs (cold every chunk), cold every tick."""
    robot = load("nao-h25")
    config = EpisodeConfig(episode_s=seconds)
    gait = load_gait("frontal", robot)
    genome = Genome.of(gait, "limit-cycle")
    controller = GaitController(robot, robot.joint_ids(gait.joints), genome.cpg(np.full((1, genome.size), 0.5)), config)
    ticks = np.concatenate(list(command_chunks(robot, controller, config)), axis=1)[0]
    control = np.repeat(ticks, robot.control_substeps, axis=0)
    state = initial_states(robot, 1)[0]
    model = robot.blind_model
    return (float(np.mean(_iterations(model, state, control, config.chunk_steps(robot)))),
            float(np.mean(_iterations(model, state, control, robot.control_substeps))))


def sensor_cost(num_envs: int, ticks: int = 300, rounds: int = 5) -> tuple[float, float]:
    """Median steps/s of standing robots, one tick a rollout call on 2 threads: sensor-less, with the env's sensors."""
    robot = load("nao-h25")
    state = initial_states(robot, num_envs)
    control = np.tile(robot.stand_ctrl, (num_envs, robot.control_substeps, 1))
    rates: dict[str, list[float]] = {"blind": [], "observed": []}
    models = {"blind": robot.blind_model, "observed": observed_model(robot, World())}
    with rollout.Rollout(nthread=2) as pool:
        for _ in range(rounds):
            for name, model in models.items():
                datas = [mujoco.MjData(model) for _ in range(2)]
                out = np.empty((num_envs, robot.control_substeps, state.shape[1]))
                sensors = np.empty((num_envs, robot.control_substeps, model.nsensordata))
                now, start = state.copy(), time.perf_counter()
                for _ in range(ticks):
                    pool.rollout([model] * num_envs, datas, now, control, nstep=robot.control_substeps,
                                 chunk_size=-(-num_envs // 2), skip_checks=True, state=out, sensordata=sensors)
                    now = np.ascontiguousarray(out[:, -1])
                rates[name].append(num_envs * robot.control_substeps * ticks / (time.perf_counter() - start))
    return float(np.median(rates["blind"])), float(np.median(rates["observed"]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--num-envs", type=int, default=64)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--action", choices=("joints", "cpg"), default="joints")
    args = parser.parse_args()
    if args.num_envs < 1 or args.rounds < 1 or not args.seconds > 0:
        parser.error("--num-envs and --rounds must be >= 1 and --seconds > 0")
    warm, cold = baseline_iterations(args.seconds)
    print(f"open-loop baseline (frontal, mid-range genes): {warm:.2f} Newton iterations a step as it runs, "
          f"{cold:.2f} started cold every tick")
    for policy in POLICIES:
        figures = vector_env_throughput(num_envs=args.num_envs, seconds=args.seconds, rounds=args.rounds,
                                        action=args.action, policy=policy)
        share, inside = rollout_share(args.num_envs, args.action, policy, args.seconds)
        print(f"{args.action} actions, {policy} policy, {args.num_envs} envs: vector_env_over_open_loop "
              f"{figures['vector_env_over_open_loop']:.3f}, {share:.0%} of a step inside rollout "
              f"({inside:,.0f} steps/s there), "
              f"{env_iterations(args.action, policy):.2f} Newton iterations a step")
    blind, observed = sensor_cost(args.num_envs)
    print(f"standing robots, one tick a rollout call: {blind:,.0f} steps/s sensor-less, {observed:,.0f} with the "
          f"environment's sensors ({observed / blind:.2f})")


if __name__ == "__main__":
    main()
