"""`gaitgen bench`: throughput figures, as ratios against a baseline run in the same process."""

from __future__ import annotations

import time

import mujoco
import numpy as np
from mujoco import rollout

from gaitgen.robots import RobotModel


def initial_states(robot: RobotModel, count: int) -> np.ndarray:
    """The stand keyframe as a full physics state, repeated `count` times."""
    data = robot.new_data()
    size = mujoco.mj_stateSize(robot.model, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    state = np.empty(size)
    mujoco.mj_getState(robot.model, data, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    return np.tile(state, (count, 1))


def rollout_steps_per_s(robot: RobotModel, threads: int, batch: int, steps: int, repeats: int = 3) -> float:
    """Plain `mujoco.rollout` of the standing robot with constant controls: steps per second."""
    model = robot.model
    datas = [mujoco.MjData(model) for _ in range(threads)]
    state0 = initial_states(robot, batch)
    control = np.broadcast_to(robot.stand_ctrl, (batch, steps, model.nu)).copy()
    best = 0.0
    with rollout.Rollout(nthread=threads) as pool:
        for _ in range(repeats):
            start = time.perf_counter()
            pool.rollout(model, datas, state0, control, nstep=steps)
            best = max(best, batch * steps / (time.perf_counter() - start))
    return best


def physics(robot: RobotModel, batch: int = 32, seconds: float = 5.0) -> dict:
    steps = int(round(seconds / robot.model.opt.timestep))
    one = rollout_steps_per_s(robot, 1, batch, steps)
    two = rollout_steps_per_s(robot, 2, batch, steps)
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
