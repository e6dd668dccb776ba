"""`gaitgen bench`: throughput figures, as ratios against a baseline run in the same process."""

from __future__ import annotations

import time
from collections.abc import Callable

import mujoco
import numpy as np
from mujoco import rollout

from gaitgen.control.gait import command_chunks, gait_controller
from gaitgen.control.timeline import EpisodeConfig
from gaitgen.gaits import Genome, load_gait
from gaitgen.progress import Steps
from gaitgen.robots import RobotModel
from gaitgen.sim.engine import Engine
from gaitgen.sim.engine import closed_loop as run_closed
from gaitgen.sim.evaluate import Evaluator
from gaitgen.sim.state import initial_states
from gaitgen.sim.task import Task

PHYSICS_REPEATS = 3


def rollout_steps_per_s(robot: RobotModel, threads: int, batch: int, steps: int, repeats: int = PHYSICS_REPEATS,
                        done: Callable[[], None] = lambda: None) -> float:
    """Plain `mujoco.rollout` of the standing robot with constant controls: steps per second.

    On the model the engine runs (sensors off: evaluation reads the state, not the sensors).
    """

    model = robot.blind_model
    datas = [mujoco.MjData(model) for _ in range(threads)]
    state0 = initial_states(robot, batch)
    control = np.broadcast_to(robot.stand_ctrl, (batch, steps, model.nu)).copy()
    best = 0.0
    with rollout.Rollout(nthread=threads) as pool:
        for _ in range(repeats):
            start = time.perf_counter()
            pool.rollout(model, datas, state0, control, nstep=steps)
            best = max(best, batch * steps / (time.perf_counter() - start))
            done()
    return best


def physics(robot: RobotModel, batch: int = 32, seconds: float = 5.0) -> dict:
    steps = int(round(seconds / robot.model.opt.timestep))
    with Steps("bench --physics", 2 * PHYSICS_REPEATS, "runs") as bar:  # minutes on 2 cores: say how far
        one = rollout_steps_per_s(robot, 1, batch, steps, done=bar.advance)
        two = rollout_steps_per_s(robot, 2, batch, steps, done=bar.advance)
    return {
        "timestep_s": robot.model.opt.timestep,
        "integrator": mujoco.mjtIntegrator(robot.model.opt.integrator).name,
        "batch": batch,
        "episode_s": seconds,
        "steps_per_s_1": one,
        "steps_per_s_2": two,
        "scaling_2_over_1": two / one,
        "realtime_factor_1": one * robot.model.opt.timestep,
        "realtime_factor_2": two * robot.model.opt.timestep,
    }


def _rate(run, work: int) -> float:
    start = time.perf_counter()
    run()
    return work / (time.perf_counter() - start)


def engine(robot: RobotModel, batch: int = 32, seconds: float = 10.0, rounds: int = 7) -> dict:
    """The engine (chunked rollout, fall checks, scoring) against one plain `mujoco.rollout` call.

    Same model, episode, threads and constant controls (the stand pose), in this process.
    The two alternate, round after round, and each figure is the median over the rounds, so a
    noisy neighbour slows both alike and the ratio measures the engine's own overhead.
    """
    config = EpisodeConfig(episode_s=seconds)
    ticks = config.ticks(robot)
    steps = ticks * robot.control_substeps
    commands = np.broadcast_to(robot.stand_ctrl, (batch, ticks, robot.model.nu)).copy()
    control = np.repeat(commands, robot.control_substeps, axis=1)
    state0 = initial_states(robot, batch)
    task = Task.of(robot)
    out: dict = {"batch": batch, "episode_s": seconds + config.settle_s, "steps_per_episode": steps, "rounds": rounds}
    work = batch * steps
    rates: dict[str, list[float]] = {f"{kind}_{w}": [] for kind in ("engine", "rollout") for w in (1, 2)}
    engines = {w: Engine(robot, w) for w in (1, 2)}
    pools = {w: rollout.Rollout(nthread=w) for w in (1, 2)}
    datas = {w: [mujoco.MjData(robot.blind_model) for _ in range(w)] for w in (1, 2)}
    closed_rounds = max(3, rounds // 2)
    # minutes on 2 cores, silent otherwise: each round's four runs, the closed loop's rounds, the memory figure
    with Steps("bench", 4 * rounds + closed_rounds + 1, "runs") as bar:
        try:
            for _ in range(rounds):  # all four in every round, so drifts in machine speed cancel
                for w in (1, 2):
                    rates[f"rollout_{w}"].append(_rate(
                        lambda: pools[w].rollout(robot.blind_model, datas[w], state0, control, nstep=steps), work))
                    rates[f"engine_{w}"].append(
                        _rate(lambda: task.score(engines[w].simulate(commands, config, task)), work))
                    bar.advance(2)
        finally:
            for w in (1, 2):
                engines[w].close()
                pools[w].close()
        series = {k: np.array(v) for k, v in rates.items()}
        for w in (1, 2):
            out[f"engine_steps_per_s_{w}"] = float(np.median(series[f"engine_{w}"]))
            out[f"rollout_steps_per_s_{w}"] = float(np.median(series[f"rollout_{w}"]))
            out[f"ratio_{w}"] = float(np.median(series[f"engine_{w}"] / series[f"rollout_{w}"]))
        out["scaling_2_over_1"] = float(np.median(series["engine_2"] / series["engine_1"]))
        out["rollout_scaling_2_over_1"] = float(np.median(series["rollout_2"] / series["rollout_1"]))
        out["engine_steps_per_s"] = out["engine_steps_per_s_2"]
        out["rollout_steps_per_s"] = out["rollout_steps_per_s_2"]
        out["ratio"] = out["ratio_2"]
        out.update(closed_loop(robot, batch=batch, seconds=seconds, rounds=closed_rounds, done=bar.advance))
        out["peak_rss_mb_population_100"] = peak_memory_mb(robot, population=100, seconds=seconds)
        bar.advance()
    return out


def closed_loop(robot: RobotModel, batch: int = 32, seconds: float = 10.0, rounds: int = 3,
                done: Callable[[], None] = lambda: None) -> dict:
    """The closed loop (one tick a rollout call, the CPG stepped between) against the open-loop engine.

    Same population (the frontal gait at mid-range genes, which stands), episode and 2 threads; the
    two alternate round after round; the figure is the median of the per-round ratios. The frontal
    gait reads nothing, so its closed loop computes no readings; `closed_loop_feedback_over_open_loop`
    runs frontal-feedback's (its reflexes and contact pull read five keys) the same way.
    """

    config = EpisodeConfig(episode_s=seconds)
    runs: dict[str, list[float]] = {"open": [], "closed": [], "feedback": []}

    def steps_per_s(run) -> float:  # the steps really simulated: a candidate that falls stops early
        start = time.perf_counter()
        traj = run()
        return traj.steps_simulated / (time.perf_counter() - start)

    def controller(name: str):
        gait = load_gait(name, robot)
        genome = Genome.of(gait, "limit-cycle")
        return gait_controller(robot, gait, genome, np.full((batch, genome.size), 0.5), config), Task.for_gait(robot, gait)

    with Engine(robot, 2) as engine:
        for _ in range(rounds):
            plain, task = controller("frontal")
            runs["open"].append(steps_per_s(lambda: engine.simulate(
                command_chunks(robot, plain, config), config, task, population=batch)))
            plain, task = controller("frontal")
            runs["closed"].append(steps_per_s(lambda: run_closed(robot, plain, config, task, workers=2)))
            reflexes, task = controller("frontal-feedback")
            runs["feedback"].append(steps_per_s(lambda: run_closed(robot, reflexes, config, task, workers=2)))
            done()
    rates = {k: np.array(v) for k, v in runs.items()}
    return {"closed_loop_steps_per_s": float(np.median(rates["closed"])),
            "open_loop_steps_per_s": float(np.median(rates["open"])),
            "closed_loop_over_open_loop": float(np.median(rates["closed"] / rates["open"])),
            "closed_loop_feedback_steps_per_s": float(np.median(rates["feedback"])),
            "closed_loop_feedback_over_open_loop": float(np.median(rates["feedback"] / rates["open"]))}


def peak_memory_mb(robot: RobotModel, population: int, seconds: float) -> float:
    """Peak resident memory of this process after one frontal generation of `population`."""
    import resource


    gait = load_gait("frontal", robot)
    evaluator = Evaluator(robot, gait, "limit-cycle", EpisodeConfig(episode_s=seconds), workers=2)
    try:
        evaluator(np.random.default_rng(0).random((population, evaluator.genome.size)))
    finally:
        evaluator.close()
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
