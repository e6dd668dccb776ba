"""The robots of an environment, one control tick at a time, each in its own world.

A row is one robot. Each tick the live rows take one servo command each and run the robot's
physics steps a tick (two at the Nao's 10 ms): one `mujoco.rollout` call for all of them (split
over threads, the caller one of them, each a call per model structure in its share: a world with
bumps has more geoms than the flat floor; `sim.threads.RolloutThreads`): the numbers
of the batched closed loop (`sim.closed_loop`), which splits its ticks the same way. A single
robot is stepped in Python instead (`sim.runner.step_row`): the same numbers without a thread
hand-over.
Every tick's solve starts cold, as each rollout call does, so both give the same numbers, and an
evolved closed-loop gait walks here exactly as in its evaluation. `cold_every` (Python stepping
only) keeps the warm start longer: every 200 steps is the open-loop engine's 1 s chunk, so an
open-loop result walks here exactly its replay.

A world's push and control delay act per row, on the row's own tick (rows restart at different
times), as `sim.in_worlds.WorldPhysics` applies them to a batch that started together.
"""

from __future__ import annotations

import mujoco
import numpy as np

from gaitgen.robots import RobotModel
from gaitgen.sensing.state import FULL
from gaitgen.sim.runner import step_row
from gaitgen.sim.threads import RolloutThreads, structure
from gaitgen.sim.worlds import World

# what the batch model computes: the sole touch sensors (as the closed loop's `touch_model`) and
# MuJoCo's accelerometer, which the closed loop does not read but a policy may
OBSERVED = (mujoco.mjtSensor.mjSENS_TOUCH, mujoco.mjtSensor.mjSENS_ACCELEROMETER)


def observed_model(robot: RobotModel, world: World, accelerometer: bool = True) -> mujoco.MjModel:
    """`world.model(robot, sensors=True)` (bumps, scaled friction, masses and servo gains, a slope)
    with the accelerometer kept beside the touch sensors: only the sensors differ (a test steps both).
    Without it (`accelerometer=False`) the model is the closed loop's own, touch sensors only (the
    batch's rate was measured the same either way: docs/results.md, "Throughput")."""
    return world.model(robot, keep=OBSERVED if accelerometer else OBSERVED[:1])


class TickPhysics:
    """`rows` robots; `place` puts one in a world at its start, `step` runs one tick of the live ones.

    `threads` threads for a batch's rollout; one row is stepped in Python (`python=True`), where
    `cold_every` physics steps (default: one tick) start the solver cold.
    """

    def __init__(self, robot: RobotModel, rows: int, threads: int = 1, python: bool | None = None,
                 cold_every: int | None = None) -> None:
        self.robot, self.rows, self.substeps = robot, rows, robot.control_substeps
        self.python = rows == 1 if python is None else python
        if cold_every is not None and not self.python:
            raise ValueError("rollout starts every call cold: a longer warm start needs Python stepping")
        self.cold_every = cold_every or self.substeps
        self.models: list[mujoco.MjModel] = [robot.model] * rows
        self.nstate = mujoco.mj_stateSize(robot.model, FULL)
        self.state = np.zeros((rows, self.nstate))
        self.sensordata = np.zeros((rows, 0))
        self._qvel = 1 + robot.model.nq  # a free joint's linear velocity in a full state (world frame)
        self._push_tick = np.full(rows, -1)
        self._kick = np.zeros((rows, 3))
        self._delay = np.zeros(rows, dtype=int)
        self._fifo = np.tile(robot.stand_ctrl, (rows, 1, 1))  # (rows, delay + 1, nu): the commands in flight
        self._structure = np.full(rows, structure(robot.model))  # each row's model structure
        self._at_rest: dict[int, np.ndarray] = {}  # a model's readings at the stand keyframe
        self._datas: dict[int, mujoco.MjData] = {}  # Python stepping / readings at rest: one a row (a model)
        self._pool = None if self.python else RolloutThreads(threads)
        self.threads = threads

    def close(self) -> None:
        if self._pool is not None:
            self._pool.close()
            self._pool = None

    def place(self, row: int, model: mujoco.MjModel, state: np.ndarray, push_tick: int, kick: np.ndarray,
              delay_ticks: int, keyframe: bool = False) -> np.ndarray:
        """Row `row` at `state` in a world (its model, a push at `push_tick` (-1: none) of `kick`, m/s
        on the torso, and a control delay); its sensor readings there (`mj_forward`, the servos
        holding the stand pose; kept a model for the stand `keyframe`)."""
        self.models[row] = model
        self._structure[row] = structure(model)
        self.state[row] = state
        self._push_tick[row], self._kick[row], self._delay[row] = push_tick, kick, delay_ticks
        if delay_ticks + 1 > self._fifo.shape[1]:
            grown = np.tile(self.robot.stand_ctrl, (self.rows, delay_ticks + 1, 1))
            grown[:, : self._fifo.shape[1]] = self._fifo
            self._fifo = grown
        self._fifo[row] = self.robot.stand_ctrl
        if self.sensordata.shape[1] != model.nsensordata:
            self.sensordata = np.zeros((self.rows, model.nsensordata))
        if not keyframe or id(model) not in self._at_rest:
            data = self._data(row, model)
            mujoco.mj_setState(model, data, state, FULL)
            data.ctrl[:] = self.robot.stand_ctrl
            mujoco.mj_forward(model, data)
            if not keyframe:
                self.sensordata[row] = data.sensordata
                return self.sensordata[row].copy()
            self._at_rest[id(model)] = data.sensordata.copy()
        self.sensordata[row] = self._at_rest[id(model)]
        return self.sensordata[row].copy()

    def _data(self, row: int, model: mujoco.MjModel) -> mujoco.MjData:
        data = self._datas.get(row)
        if data is None or data.model is not model:  # a new world: its own MjData
            data = self._datas[row] = mujoco.MjData(model)
        return data

    def step(self, rows: np.ndarray, commands: np.ndarray, ticks: np.ndarray) -> np.ndarray:
        """One tick of `rows` (sorted) under servo commands (rows, nu) at their ticks (rows,): the
        physics states of each step, (rows, substeps, nstate); `state` and `sensordata` keep the last."""
        state = self.state[rows]
        pushed = self._push_tick[rows] == ticks
        if pushed.any():  # an instant change of the torso's velocity: the impulse, exactly
            state[pushed, self._qvel : self._qvel + 3] += self._kick[rows[pushed]]
        control = np.repeat(self._delayed(rows, commands)[:, None], self.substeps, axis=1)
        states = np.empty((rows.size, self.substeps, self.nstate))
        sensordata = np.empty((rows.size, self.substeps, self.sensordata.shape[1]))
        if self.python:
            for k, row in enumerate(rows):
                model = self.models[row]
                data = self._data(row, model)
                mujoco.mj_setState(model, data, state[k], FULL)
                step_row(model, data, control[k], states[k], sensordata[k], cold_every=self.cold_every,
                         c0=int(ticks[k]) * self.substeps)
        else:
            self._rollout(rows, state, control, states, sensordata)
        self.state[rows] = states[:, -1]
        self.sensordata[rows] = sensordata[:, -1]
        return states

    def _delayed(self, rows: np.ndarray, commands: np.ndarray) -> np.ndarray:
        """The commands the servos get this tick: each row's own from `delay` ticks ago (the stand pose before)."""
        if self._fifo.shape[1] == 1:
            return commands
        fifo = self._fifo[rows]
        fifo[:, 1:] = fifo[:, :-1].copy()
        fifo[:, 0] = commands
        self._fifo[rows] = fifo
        return fifo[np.arange(rows.size), self._delay[rows]]

    def _rollout(self, rows: np.ndarray, state: np.ndarray, control: np.ndarray, states: np.ndarray,
                 sensordata: np.ndarray) -> None:
        """One rollout call a tick, the rows of each model structure next to each other (a list of
        models must agree in their sizes: `RolloutThreads` makes a call per structure in a share)."""
        keys = self._structure[rows]
        if (keys == keys[0]).all():  # the common case: one structure, this tick's own arrays, no copies
            self._pool.rollout([self.models[r] for r in rows], state, control, self.substeps, states, sensordata,
                               int(keys[0]))
            return
        order = np.argsort(keys, kind="stable")
        out_states, out_sensors = np.empty_like(states), np.empty_like(sensordata)
        self._pool.rollout([self.models[r] for r in rows[order]], np.ascontiguousarray(state[order]),
                           np.ascontiguousarray(control[order]), self.substeps, out_states, out_sensors, keys[order])
        states[order], sensordata[order] = out_states, out_sensors
