"""The evaluation engine: a population's CPGs in numpy, the physics in `mujoco.rollout`.

The CPG has no feedback by default, so each candidate's commands are computed ahead of the
physics (vectorised over the population, one chunk ahead); the physics runs on C threads in
chunks of about a second through the one chunk loop (`runner.run_chunks`), and candidates
that fell (or whose physics failed) are dropped at each chunk's end.

Closed loops (`closed_loop`, batched; `run_per_step`, the Python reference) advance one control
tick at a time, a `control.Controller` reading that tick's sensors (`sim/closed_loop.py`).
On an open-loop gait the reference gives exactly the batched open-loop numbers (a test).
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from gaitgen.control.base import Controller
from gaitgen.control.timeline import EpisodeConfig
from gaitgen.robots import RobotModel
from gaitgen.sensing.state import StateSensors, touch_model
from gaitgen.sim.closed_loop import CHECK_TICKS, ClosedLoop
from gaitgen.sim.runner import OpenLoop, RolloutPhysics, StepPhysics, run_chunks, split
from gaitgen.sim.state import initial_states
from gaitgen.sim.task import Task
from gaitgen.sim.trajectories import Recorder, Trajectories


def new_trajectories(robot: RobotModel, population: int, config: EpisodeConfig, keep_qpos: bool) -> Trajectories:
    steps = config.ticks(robot) * robot.control_substeps
    return Trajectories.empty(robot, population, steps, config.settle_ticks(robot) * robot.control_substeps, keep_qpos)


class Engine:
    """Runs batches of episodes of one robot on a pool of `workers` threads."""

    def __init__(self, robot: RobotModel, workers: int = 1) -> None:
        self.robot = robot
        self.workers = workers
        self.model = robot.blind_model  # sensors off: the engine reads states, never sensors
        self._physics = RolloutPhysics(self.model, workers)

    def close(self) -> None:
        self._physics.close()

    def __enter__(self) -> Engine:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def simulate(self, commands: np.ndarray | Iterator[np.ndarray], config: EpisodeConfig, task: Task,
                 keep_qpos: bool = False, population: int | None = None,
                 resume: Trajectories | None = None) -> Trajectories:
        """Run the episodes; `commands` is (population, ticks, nu) or `command_chunks(...)`.

        With `resume` (rows of an earlier, shorter run of the same candidates, all started on the
        same chunk), the episode continues from the state its last chunk started from: the
        stored steps before it are kept, and `commands` must start at that chunk's tick.
        """
        robot = self.robot
        per_chunk = config.chunk_steps(robot) // robot.control_substeps
        if isinstance(commands, np.ndarray):
            population = commands.shape[0]
            commands = split(commands, per_chunk)
        if population is None:
            raise ValueError("population is needed with a stream of command chunks")
        result = new_trajectories(robot, population, config, keep_qpos)
        state, c0 = initial_states(robot, population), 0
        if resume is not None:
            c0 = _continue_from(result, resume)
            state = resume.chunk_state
        result.steps_simulated = run_chunks(self._physics, state, OpenLoop(commands), Recorder(robot, task, result),
                                            robot.control_substeps, c0)
        return result


def _continue_from(result: Trajectories, earlier: Trajectories) -> int:
    """Copy what `earlier` stored before its last chunk; the step to go on from."""
    steps = np.unique(earlier.chunk_step)
    if steps.size != 1 or (earlier.fall_step >= 0).any():
        raise ValueError("only rows that did not fall, and started their last chunk together, can be continued")
    c0 = int(steps[0])
    result.torso[:, :c0] = earlier.torso[:, :c0]
    result.power[:, :c0] = earlier.power[:, :c0]
    if result.qpos is not None and earlier.qpos is not None:
        result.qpos[:, :c0] = earlier.qpos[:, :c0]
    return c0


def run_per_step(robot: RobotModel, controller: Controller, config: EpisodeConfig, task: Task,
                 keep_qpos: bool = False) -> Trajectories:
    """The reference loop: one MjData a row stepped in Python, the controller reading the sensors
    every tick. The solver starts cold every `config.chunk_s`, as each rollout chunk does: with an
    open-loop controller and the default chunks it gives the open-loop engine's numbers, with
    one-tick chunks those of `closed_loop`."""
    state = initial_states(robot, controller.rows)
    physics = StepPhysics(robot.model, state, config.chunk_steps(robot))
    return _close_the_loop(robot, controller, config, task, keep_qpos, physics, robot.model, state)


def closed_loop(robot: RobotModel, controller: Controller, config: EpisodeConfig, task: Task, workers: int = 1,
                keep_qpos: bool = False) -> Trajectories:
    """The batched closed loop: the controller's rows one control tick at a time on rollout threads.

    One row (a validation, a replay) is stepped in Python instead, its solver started cold every
    tick as rollout's is: the same numbers (a test), without a thread hand-over and a rollout call
    a tick."""
    model = touch_model(robot)
    state = initial_states(robot, controller.rows)
    if controller.rows == 1:
        physics = StepPhysics(model, state, robot.control_substeps)
        return _close_the_loop(robot, controller, config, task, keep_qpos, physics, model, state)
    physics = RolloutPhysics(model, workers, sensors=True, per_thread=True)
    try:
        return _close_the_loop(robot, controller, config, task, keep_qpos, physics, model, state)
    finally:
        physics.close()


def _close_the_loop(robot, controller, config, task, keep_qpos, physics, model, state) -> Trajectories:
    sensors = StateSensors(robot, model)
    first = sensors.at_rest([model] * state.shape[0], state)
    source = ClosedLoop(robot, controller, config, sensors, physics.touch, first)
    result = new_trajectories(robot, state.shape[0], config, keep_qpos)
    result.steps_simulated = run_chunks(physics, state, source, Recorder(robot, task, result, CHECK_TICKS),
                                        robot.control_substeps)
    return result
