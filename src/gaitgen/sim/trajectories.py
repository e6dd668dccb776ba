"""What a batch of episodes leaves behind, and how each chunk of physics states is recorded.

A chunk of states (rows, n, nstate) is checked for the rows that fell or whose physics failed
(cheap, done first so the next chunk's physics can start), then stored: torso pose, actuator
power, optionally every qpos, and the state each row's latest chunk started from (so an
episode can be continued from there, see `Evaluator.validate`). A closed loop's chunks are one
control tick each: its recorder gathers `every` of them and checks and stores them at once.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from gaitgen.robots import RobotModel
from gaitgen.sensing.state import StateLayout
from gaitgen.sim.task import Task

MAX_JOINT_SPEED = 200.0  # rad/s: beyond this the physics has blown up, whatever the integrator says


@dataclass
class Trajectories:
    """What the scoring needs from a batch of episodes, one row per candidate.

    torso: (population, steps, 7) torso position and quaternion after each physics step (NaN
    after a fall); power: actuator mechanical power |tau . qdot| per step; fall_step: first
    step at which the robot counted as fallen (-1: never); failure: why the physics failed;
    chunk_state / chunk_step: the full state each row's last chunk started from, and its step.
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
    chunk_state: np.ndarray | None = None  # (population, nstate)
    chunk_step: np.ndarray | None = None  # (population,)

    @classmethod
    def empty(cls, robot: RobotModel, population: int, steps: int, settle_steps: int, keep_qpos: bool) -> Trajectories:
        nstate = mujoco.mj_stateSize(robot.model, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        return cls(
            torso=np.full((population, steps, 7), np.nan),
            power=np.zeros((population, steps)),
            fall_step=np.full(population, -1),
            failure=[None] * population,
            timestep=robot.model.opt.timestep,
            settle_steps=settle_steps,
            qpos=np.full((population, steps, robot.model.nq), np.nan) if keep_qpos else None,
            start=robot.stand_qpos[:7].copy(),
            chunk_state=np.full((population, nstate), np.nan),
            chunk_step=np.zeros(population, dtype=int),
        )

    def rows(self, index: np.ndarray) -> Trajectories:
        """A copy of some rows (e.g. a generation's best, to continue its episode)."""
        return Trajectories(
            self.torso[index].copy(), self.power[index].copy(), self.fall_step[index].copy(),
            [self.failure[i] for i in index], self.timestep, self.settle_steps, 0,
            None if self.qpos is None else self.qpos[index].copy(), self.start.copy(),
            self.chunk_state[index].copy(), self.chunk_step[index].copy(),
        )


@dataclass(frozen=True)
class Stops:
    """Where each row of a chunk stopped: `first` is the stopping step (n if none)."""

    ended: np.ndarray
    first: np.ndarray
    broken: np.ndarray
    sane: np.ndarray
    expected: np.ndarray

    @classmethod
    def none(cls, rows: int) -> Stops:
        """No row ended (a gathered chunk, checked later with the others)."""
        empty = np.zeros((rows, 0), dtype=bool)
        return cls(np.zeros(rows, dtype=bool), np.zeros(rows, dtype=int), empty, empty, np.zeros(0))


class Recorder:
    """Checks and stores chunks of one robot's states into a `Trajectories`.

    `every` > 1 gathers that many chunks (of the same rows) and checks and stores them as one:
    for a closed loop's one-tick chunks that is one numpy pass a tenth of a second instead of
    one a tick. A row that fell then runs on for the rest of its gathered chunks; what it does
    after its fall is not stored, and the rows that did not fall never see it.
    """

    def __init__(self, robot: RobotModel, task: Task, result: Trajectories, every: int = 1) -> None:
        self.robot, self.task, self.result, self.every = robot, task, result, every
        self.layout = StateLayout.of(robot.model)
        self._states: list[np.ndarray] = []
        self._controls: list[np.ndarray] = []
        self._c0, self._whole, self._stops = 0, None, None  # a gathered chunk: its start, states, checks

    def started(self, rows: np.ndarray, c0: int, state: np.ndarray) -> None:
        """Rows `rows` start a chunk at step c0 from `state` (rows, nstate)."""
        if self._states:  # inside a gathered chunk: it started with the first
            return
        self.result.chunk_state[rows] = state
        self.result.chunk_step[rows] = c0

    def stops(self, states: np.ndarray, c0: int) -> Stops:
        """Which rows of a chunk fell or failed: at once, or (gathering) when the gathered chunk is full."""
        if self.every == 1:
            return self.check(states, c0)
        if not self._states:
            self._c0 = c0
        self._states.append(states)
        if len(self._states) < self.every and c0 + states.shape[1] < self.result.torso.shape[1]:
            return Stops.none(states.shape[0])
        self._whole, self._states = np.concatenate(self._states, axis=1), []
        self._stops = self.check(self._whole, self._c0)
        return self._stops

    def record(self, rows: np.ndarray, c0: int, states: np.ndarray, control: np.ndarray,
               stops: Stops | None = None) -> np.ndarray:
        """Store a chunk of states (rows, n, nstate) from step c0 under (rows, n, nu) controls; which rows ended."""
        if self.every == 1:
            return self.store(rows, c0, states, control, stops)
        self._controls.append(control)
        if self._stops is None:
            return np.zeros(rows.size, dtype=bool)
        controls, self._controls = np.concatenate(self._controls, axis=1), []
        stops, self._stops = self._stops, None
        return self.store(rows, self._c0, self._whole, controls, stops)

    def check(self, states: np.ndarray, c0: int | np.ndarray) -> Stops:
        """Which rows of a chunk of states (rows, n, nstate) from step c0 (or each row's own, (rows,))
        fell or failed, and when.

        A row ends when its robot fell or its physics failed (non-finite state, a MuJoCo reset
        that sends the clock back, or joint speeds no motor can reach).
        """
        timestep = self.robot.model.opt.timestep
        n = states.shape[1]
        qpos, qvel = self.layout.qpos(states), self.layout.qvel(states)
        expected = (np.asarray(c0)[..., None] + 1 + np.arange(n)) * timestep  # (n,) or (rows, n)
        clock = np.abs(self.layout.time(states) - expected) < 0.5 * timestep
        speed = np.abs(qvel[:, :, 6:])  # a NaN's max is NaN: not below the limit
        if clock.all() and np.isfinite(states).all() and speed.max(initial=0.0) < MAX_JOINT_SPEED:
            sane = np.ones(states.shape[:2], dtype=bool)  # the common case, from three whole-array tests
        else:
            sane = np.isfinite(states).all(axis=2) & clock & (speed.max(axis=2, initial=0.0) < MAX_JOINT_SPEED)
        broken = ~sane
        stop = self.task.fallen(qpos[:, :, 2], qpos[:, :, 3:7]) | broken
        ended = stop.any(axis=1)
        return Stops(ended, np.where(ended, stop.argmax(axis=1), n), broken, sane, expected)

    def store(self, rows: np.ndarray, c0: int, states: np.ndarray, control: np.ndarray,
              stops: Stops | None = None) -> np.ndarray:
        """Store checked states (rows, n, nstate) from step c0 under (rows, n, nu) controls; which rows ended."""
        stops = stops or self.check(states, c0)
        robot, result = self.robot, self.result
        n = states.shape[1]
        qpos, qvel = self.layout.qpos(states), self.layout.qvel(states)
        first = stops.first
        keep = np.arange(n)[None, :] <= first[:, None]
        joint_q = qpos[:, :, robot.qpos_index]
        joint_v = qvel[:, :, robot.qvel_index]
        torque = np.clip(robot.servo_kp * (control - joint_q), -robot.force_limit, robot.force_limit)
        power = np.abs(torque * joint_v).sum(axis=2)
        result.torso[rows, c0 : c0 + n] = np.where(keep[:, :, None], qpos[:, :, :7], np.nan)
        result.power[rows, c0 : c0 + n] = np.where(keep & stops.sane, np.nan_to_num(power), 0.0)
        if result.qpos is not None:
            result.qpos[rows, c0 : c0 + n] = np.where(keep[:, :, None], qpos, np.nan)
        for k in np.flatnonzero(stops.ended):
            step = c0 + int(first[k])
            if stops.broken[k, first[k]]:
                result.failure[rows[k]] = _failure_reason(states[k, first[k]], stops.expected[first[k]], step, robot.model)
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
