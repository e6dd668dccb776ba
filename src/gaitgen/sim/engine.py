"""The evaluation engine: a whole population's CPGs in numpy, the physics in `mujoco.rollout`.

The CPG has no feedback by default, so every candidate's commands for the whole episode are
computed before the physics runs (vectorised over the population). The physics then runs on
C threads in chunks of about a second; candidates that fell (or whose physics failed) are
dropped at each chunk's end, so no step is spent on a robot lying on the floor.

`run_per_step` is the closed-loop path for gaits with feedback: one tick at a time in Python.
On an open-loop gait it gives exactly the numbers of the batched path (a test shows it).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from collections.abc import Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Callable

import mujoco
import numpy as np
from mujoco import rollout

from gaitgen.cpg import trajectory
from gaitgen.robots import RobotModel
from gaitgen.sim.episode import CommandShaper, EpisodeConfig
from gaitgen.sim.posture import fallen

FULL = mujoco.mjtState.mjSTATE_FULLPHYSICS
MAX_JOINT_SPEED = 200.0  # rad/s: beyond this the physics has blown up, whatever the integrator says


@dataclass
class Trajectories:
    """What the scoring needs from a batch of episodes, one row per candidate.

    torso: (population, steps, 7) torso position and quaternion after each physics step (NaN
    after a fall); power: actuator mechanical power |tau . qdot| per step; fall_step: first
    step at which the robot counted as fallen (-1: never); failure: why the physics failed.
    """

    torso: np.ndarray
    power: np.ndarray
    fall_step: np.ndarray
    failure: list[str | None]
    timestep: float
    settle_steps: int
    steps_simulated: int = 0
    qpos: np.ndarray | None = None  # (population, steps, nq) when asked for (replays, videos)
    start: np.ndarray = field(default_factory=lambda: np.zeros(7))


def initial_states(robot: RobotModel, count: int) -> np.ndarray:
    """The stand keyframe as full physics states, (count, nstate)."""
    data = robot.new_data()
    state = np.empty(mujoco.mj_stateSize(robot.model, FULL))
    mujoco.mj_getState(robot.model, data, state, FULL)
    return np.tile(state, (count, 1))


def command_chunks(robot: RobotModel, joint_ids: np.ndarray, oscillator, config: EpisodeConfig) -> Iterator[np.ndarray]:
    """Servo commands chunk by chunk, (population, chunk ticks, nu) each, computed when asked.

    The engine asks for chunk k + 1 while the physics of chunk k runs on its threads, so the
    CPG integration (Python-level, one numpy call a tick) costs no wall time of its own.
    """
    ticks = config.ticks(robot)
    per_chunk = config.chunk_steps(robot) // robot.control_substeps
    dt = robot.biped.physics.control_period
    shaper = CommandShaper(robot, joint_ids, oscillator.shape[0], config.settle_s)
    for t0 in range(0, ticks, per_chunk):
        cpg = trajectory(oscillator, min(per_chunk, ticks - t0), dt)
        commands = np.empty((cpg.shape[0], cpg.shape[1], robot.model.nu))
        for k in range(cpg.shape[1]):
            commands[:, k] = shaper(t0 + k, cpg[:, k])
        yield commands


def open_loop_commands(robot: RobotModel, joint_ids: np.ndarray, oscillator, config: EpisodeConfig) -> np.ndarray:
    """Servo commands of every candidate for every tick, (population, ticks, nu)."""
    return np.concatenate(list(command_chunks(robot, joint_ids, oscillator, config)), axis=1)


def _split(commands: np.ndarray, per_chunk: int) -> Iterator[np.ndarray]:
    for t0 in range(0, commands.shape[1], per_chunk):
        yield commands[:, t0 : t0 + per_chunk]


class Engine:
    """Runs batches of episodes on a pool of `workers` threads (one MjData each)."""

    def __init__(self, robot: RobotModel, workers: int = 1) -> None:
        if workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self.robot = robot
        self.workers = workers
        self.model = robot.blind_model
        self._datas = [mujoco.MjData(self.model) for _ in range(workers)]
        self._pool = rollout.Rollout(nthread=workers)
        self._physics = ThreadPoolExecutor(max_workers=1, thread_name_prefix="physics")

    def close(self) -> None:
        self._physics.shutdown()
        self._pool.close()

    def __enter__(self) -> Engine:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def simulate(self, commands: np.ndarray | Iterator[np.ndarray], config: EpisodeConfig,
                 keep_qpos: bool = False, population: int | None = None) -> Trajectories:
        """Run the episodes; `commands` is (population, ticks, nu) or `command_chunks(...)`.

        While chunk k's physics runs (C threads, the GIL released), chunk k - 1 is recorded and
        chunk k + 1's commands are computed here; only the cheap fall check stands between two
        chunks. Every candidate sees the same computations as one after the other.
        """
        robot = self.robot
        sub = robot.control_substeps
        per_chunk = config.chunk_steps(robot) // sub
        ticks = config.ticks(robot)
        if isinstance(commands, np.ndarray):
            population, ticks, _ = commands.shape
            commands = _split(commands, per_chunk)
        if population is None:
            raise ValueError("population is needed with a stream of command chunks")
        steps = ticks * sub
        result = empty_trajectories(robot, population, steps, config, keep_qpos)
        state = initial_states(robot, population)
        alive = np.arange(population)
        chunk = next(commands, None)
        if chunk is None:
            return result
        control = np.repeat(chunk, sub, axis=1)
        physics = self._start(state, control)
        upcoming = next(commands, None)  # computed while chunk 0's physics runs
        c0 = 0
        while physics is not None:
            states, _ = physics.result()
            c1 = c0 + control.shape[1]
            result.steps_simulated += alive.size * (c1 - c0)
            stops = find_stops(robot, states, c0)
            state[alive] = states[:, -1]
            survivors = alive[~stops.ended]
            physics, next_control = None, None
            if upcoming is not None and survivors.size:  # start the next chunk before the bookkeeping
                next_control = np.repeat(upcoming[survivors], sub, axis=1)
                physics = self._start(state[survivors], next_control)
            record_chunk(robot, result, alive, c0, states, control, stops)
            upcoming = next(commands, None) if physics is not None else None
            alive, control, c0 = survivors, next_control, c1
        return result

    def _start(self, state: np.ndarray, control: np.ndarray) -> Future:
        """One chunk's physics on the thread pool, in the background."""
        return self._physics.submit(self._pool.rollout, self.model, self._datas, state, control, nstep=control.shape[1])


def run_per_step(
    robot: RobotModel,
    joint_ids: np.ndarray,
    oscillator,
    config: EpisodeConfig,
    feedback: Callable[[list[mujoco.MjData]], np.ndarray] | None = None,
    keep_qpos: bool = False,
) -> Trajectories:
    """Closed-loop path: each tick reads the simulation, may feed it back into the CPG, steps it.

    `feedback(datas)` returns the CPG input s, (population, oscillators), or None for open loop.
    """
    model = robot.model
    population = oscillator.shape[0]
    sub = robot.control_substeps
    ticks = config.ticks(robot)
    steps = ticks * sub
    chunk = config.chunk_steps(robot)
    dt = robot.biped.physics.control_period
    result = empty_trajectories(robot, population, steps, config, keep_qpos)
    datas = [mujoco.MjData(model) for _ in range(population)]
    for data, state in zip(datas, initial_states(robot, population)):
        mujoco.mj_setState(model, data, state, FULL)
    shaper = CommandShaper(robot, joint_ids, population, config.settle_s)
    alive = np.ones(population, dtype=bool)
    nstate = mujoco.mj_stateSize(model, FULL)
    for tick in range(ticks):
        command = shaper(tick, oscillator.targets())
        c0 = tick * sub
        if c0 % chunk == 0:
            for data in datas:
                data.qacc_warmstart[:] = 0.0  # as each rollout chunk starts
        live = np.flatnonzero(alive)
        states = np.zeros((live.size, sub, nstate))
        for k, p in enumerate(live):
            datas[p].ctrl[:] = command[p]
            for s in range(sub):
                mujoco.mj_step(model, datas[p])
                mujoco.mj_getState(model, datas[p], states[k, s], FULL)
        control = np.repeat(command[live, None], sub, axis=1)
        alive[live] = ~record_chunk(robot, result, live, c0, states, control)
        result.steps_simulated += live.size * sub
        oscillator.step(dt, None if feedback is None else feedback(datas))
        if not alive.any():
            break
    return result


def empty_trajectories(robot: RobotModel, population: int, steps: int, config: EpisodeConfig, keep_qpos: bool) -> Trajectories:
    return Trajectories(
        torso=np.full((population, steps, 7), np.nan),
        power=np.zeros((population, steps)),
        fall_step=np.full(population, -1),
        failure=[None] * population,
        timestep=robot.model.opt.timestep,
        settle_steps=config.settle_ticks(robot) * robot.control_substeps,
        qpos=np.full((population, steps, robot.model.nq), np.nan) if keep_qpos else None,
        start=robot.stand_qpos[:7].copy(),
    )


@dataclass(frozen=True)
class Stops:
    """Where each row of a chunk stopped: `first` is the stopping step (n if none)."""

    ended: np.ndarray
    first: np.ndarray
    broken: np.ndarray
    sane: np.ndarray
    expected: np.ndarray


def find_stops(robot: RobotModel, states: np.ndarray, c0: int) -> Stops:
    """Which rows of a chunk of states (rows, n, nstate) from step c0 fell or failed, and when.

    A row ends when its robot fell or its physics failed (non-finite state, a MuJoCo reset
    that sends the clock back, or joint speeds no motor can reach).
    """
    model = robot.model
    nq, nv = model.nq, model.nv
    n = states.shape[1]
    qpos = states[:, :, 1 : 1 + nq]
    qvel = states[:, :, 1 + nq : 1 + nq + nv]
    expected = (c0 + 1 + np.arange(n)) * model.opt.timestep
    sane = np.isfinite(states).all(axis=2) & (np.abs(states[:, :, 0] - expected) < 0.5 * model.opt.timestep)
    sane &= np.abs(np.nan_to_num(qvel[:, :, 6:], nan=np.inf)).max(axis=2) < MAX_JOINT_SPEED
    broken = ~sane
    stop = fallen(qpos[:, :, 2], qpos[:, :, 3:7], robot.stand_height) | broken
    ended = stop.any(axis=1)
    return Stops(ended, np.where(ended, stop.argmax(axis=1), n), broken, sane, expected)


def record_chunk(robot: RobotModel, result: Trajectories, rows: np.ndarray, c0: int, states: np.ndarray,
                 control: np.ndarray, stops: Stops | None = None) -> np.ndarray:
    """Store a chunk of states (rows, n, nstate) starting at step c0; return which rows ended."""
    stops = stops or find_stops(robot, states, c0)
    model = robot.model
    nq, nv = model.nq, model.nv
    n = states.shape[1]
    qpos = states[:, :, 1 : 1 + nq]
    qvel = states[:, :, 1 + nq : 1 + nq + nv]
    first = stops.first
    keep = np.arange(n)[None, :] <= first[:, None]
    joint_q = qpos[:, :, robot.qpos_index]
    joint_v = qvel[:, :, robot.qvel_index]
    torque = np.clip(robot.servo_kp * (control - joint_q), -robot.max_torque, robot.max_torque)
    power = np.abs(torque * joint_v).sum(axis=2)
    result.torso[rows, c0 : c0 + n] = np.where(keep[:, :, None], qpos[:, :, :7], np.nan)
    result.power[rows, c0 : c0 + n] = np.where(keep & stops.sane, np.nan_to_num(power), 0.0)
    if result.qpos is not None:
        result.qpos[rows, c0 : c0 + n] = np.where(keep[:, :, None], qpos, np.nan)
    for k in np.flatnonzero(stops.ended):
        step = c0 + int(first[k])
        if stops.broken[k, first[k]]:
            result.failure[rows[k]] = _failure_reason(states[k, first[k]], stops.expected[first[k]], step, model)
            result.torso[rows[k], step] = np.nan
        result.fall_step[rows[k]] = step
    return stops.ended


def _failure_reason(state: np.ndarray, expected_time: float, step: int, model: mujoco.MjModel) -> str:
    t = (step + 1) * model.opt.timestep
    if not np.isfinite(state).all():
        return f"physics diverged (non-finite state) at t={t:.3f} s"
    if abs(state[0] - expected_time) >= 0.5 * model.opt.timestep:
        return f"physics diverged (MuJoCo reset the simulation) at t={t:.3f} s"
    return f"physics diverged (joint speed over {MAX_JOINT_SPEED:g} rad/s) at t={t:.3f} s"
