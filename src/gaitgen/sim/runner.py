"""The one chunk loop: a batch's physics in chunks, the fallen dropped at each chunk's end.

    steps = run_chunks(physics, state, source, recorder, substeps)

`physics` steps rows of states under controls (`RolloutPhysics`: `mujoco.rollout` on C threads,
in the background; `StepPhysics`: one MjData a row stepped in Python, the closed-loop reference);
`source` makes each chunk's servo commands (open loop: made while the previous chunk's physics
runs; closed loop: from the states that chunk ended in); `recorder` checks a chunk for falls
(first, so the next chunk can start) and then stores it. Evaluation, replay, race and the
per-step path all run this loop; only their physics, source and recorder differ.
"""

from __future__ import annotations

from collections.abc import Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Protocol

import mujoco
import numpy as np
from mujoco import rollout

from gaitgen.sensing.state import FULL
from gaitgen.sim.threads import RolloutThreads


class ChunkPhysics(Protocol):
    def start(self, rows: np.ndarray, c0: int, state: np.ndarray, control: np.ndarray) -> Future: ...


class ChunkSource(Protocol):
    prefetch: bool  # True: commands do not depend on the states (open loop)

    def next(self, rows: np.ndarray, states: np.ndarray | None) -> np.ndarray | None: ...


class ChunkRecorder(Protocol):
    def started(self, rows: np.ndarray, c0: int, state: np.ndarray) -> None: ...

    def stops(self, states: np.ndarray, c0: int): ...

    def record(self, rows: np.ndarray, c0: int, states: np.ndarray, control: np.ndarray, stops) -> object: ...


class OpenLoop:
    """A stream of full-population command chunks (population, ticks, nu) as a source."""

    prefetch = True

    def __init__(self, chunks: Iterator[np.ndarray]) -> None:
        self._chunks = chunks

    def next(self, rows: np.ndarray, states: np.ndarray | None) -> np.ndarray | None:
        return next(self._chunks, None)


def split(commands: np.ndarray, per_chunk: int) -> Iterator[np.ndarray]:
    """Whole-episode commands (population, ticks, nu) as chunks of `per_chunk` ticks."""
    for t0 in range(0, commands.shape[1], per_chunk):
        yield commands[:, t0 : t0 + per_chunk]


def run_chunks(physics: ChunkPhysics, state: np.ndarray, source: ChunkSource, recorder: ChunkRecorder, substeps: int,
               c0: int = 0) -> int:
    """Run rows of `state` (population, nstate) from step c0 until the source ends or all stopped.

    Returns the physics steps simulated. While chunk k's physics runs (C threads, the GIL
    released), an open-loop source makes chunk k + 1 and chunk k - 1 is recorded; only the
    cheap stop check stands between two chunks.
    """
    alive = np.arange(state.shape[0])
    chunk = source.next(alive, None)
    if chunk is None:
        return 0
    control = np.repeat(chunk[alive], substeps, axis=1)
    recorder.started(alive, c0, state)
    pending: Future | None = physics.start(alive, c0, state, control)
    upcoming = source.next(alive, None) if source.prefetch else None
    simulated = 0
    while pending is not None:
        states = pending.result()
        c1 = c0 + control.shape[1]
        simulated += alive.size * (c1 - c0)
        stops = recorder.stops(states, c0)
        ended = np.asarray(stops.ended)
        if ended.any():
            going = ~ended
            survivors, kept = alive[going], states[going]
        else:  # the usual chunk: no row to drop (no copies of a closed loop's every tick)
            survivors, kept = alive, states
        last = kept[:, -1]
        if not source.prefetch and survivors.size:
            upcoming = source.next(survivors, kept)
        pending, next_control = None, None
        if upcoming is not None and survivors.size:  # start the next chunk before the bookkeeping
            rows = upcoming if survivors.size == upcoming.shape[0] else upcoming[survivors]  # all rows: in order
            next_control = np.repeat(rows, substeps, axis=1)
            recorder.started(survivors, c1, last)
            pending = physics.start(survivors, c1, last, next_control)
        recorder.record(alive, c0, states, control, stops)
        upcoming = source.next(survivors, None) if pending is not None and source.prefetch else None
        alive, control, c0 = survivors, next_control, c1
    return simulated


class RolloutPhysics:
    """`mujoco.rollout` on `workers` threads (one MjData each), each chunk in the background.

    `sensors`: keep each row's sensor readings after its chunk's last step (`touch(rows)`), for a
    closed loop; `per_thread`: a closed loop's one-tick chunks, run on the calling thread (it waits
    for them anyway: no hand-over to the background thread) and split between it and helper
    threads, one share of the rows a thread (`threads.RolloutThreads`): too short to share out in
    rollout's default small tasks (docs/results.md, "Throughput", says what each step gained), and
    rows of several model structures in one batch (`structure_for`);
    `keep_warm`: step each row in Python on an MjData of its own that lives from chunk to chunk, so
    the solver's warm start carries over as in a plain MuJoCo loop (rollout starts every call
    cold): the check that a walk does not depend on where the chunks fall. Subclasses may give
    each row its own model (`model_for`) or change the state and controls a chunk starts with
    (`start`).
    """

    def __init__(self, model: mujoco.MjModel, workers: int, sensors: bool = False, per_thread: bool = False,
                 keep_warm: bool = False) -> None:
        if workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self.model, self.workers, self.sensors, self.per_thread = model, workers, sensors, per_thread
        self.keep_warm, self._kept = keep_warm, {}
        self._datas = [] if per_thread else [mujoco.MjData(model) for _ in range(workers)]  # RolloutThreads has its own
        self._pool = RolloutThreads(workers) if per_thread else rollout.Rollout(nthread=workers)
        # open-loop chunks run in the background; a closed loop's ticks on the caller (`start`)
        self._thread = None if per_thread else ThreadPoolExecutor(max_workers=1, thread_name_prefix="physics")
        self.rows, self.sensordata = np.empty(0, dtype=int), np.empty((0, model.nsensordata))

    def start(self, rows: np.ndarray, c0: int, state: np.ndarray, control: np.ndarray) -> Future:
        if not self.per_thread:
            return self._thread.submit(self._run, rows, state, control)
        done: Future = Future()  # a closed loop's tick: run here, its caller waits for it anyway (no hand-over)
        try:
            done.set_result(self._run(rows, state, control))
        except Exception as error:  # raised where a background chunk's would be: at result()
            done.set_exception(error)
        return done

    def model_for(self, rows: np.ndarray):
        """The model of these rows: one for all (or, in a subclass, a list of one a row)."""
        return self.model

    def structure_for(self, rows: np.ndarray) -> int | np.ndarray:
        """These rows' model structures for `RolloutThreads` (an int: one for all; in a subclass, one a row)."""
        return 0

    def _run(self, rows: np.ndarray, state: np.ndarray, control: np.ndarray) -> np.ndarray:
        rows_n, nstep = state.shape[0], control.shape[1]
        model = self.model_for(rows)
        models = model if isinstance(model, list) else [model] * rows_n
        states = np.empty((rows_n, nstep, state.shape[1]))
        sensordata = np.empty((rows_n, nstep, self.model.nsensordata))
        if self.keep_warm:
            self._step_kept(rows, models, state, control, states, sensordata)
        elif self.per_thread:
            self._pool.rollout(models, np.ascontiguousarray(state), np.ascontiguousarray(control), nstep, states,
                               sensordata, self.structure_for(rows))
        else:
            self._pool.rollout(models, self._datas, np.ascontiguousarray(state), np.ascontiguousarray(control),
                               nstep=nstep, state=states, sensordata=sensordata, skip_checks=True)
        if self.sensors:
            self.rows, self.sensordata = rows, sensordata[:, -1]
        return states

    def _step_kept(self, rows: np.ndarray, models: list[mujoco.MjModel], state: np.ndarray, control: np.ndarray,
                   states: np.ndarray, sensordata: np.ndarray) -> None:
        """`keep_warm`'s chunk: each row's own MjData set to the chunk's first state (which a push may
        have changed) and stepped, its warm start left as the last step put it."""
        for k, row in enumerate(rows):
            row_model = models[k]
            data = self._kept.setdefault(int(row), mujoco.MjData(row_model))
            mujoco.mj_setState(row_model, data, state[k], FULL)
            step_row(row_model, data, control[k], states[k], sensordata[k])

    def touch(self, rows: np.ndarray) -> np.ndarray:
        """The readings of these rows after their last chunk (rows: a sorted subset of the last chunk's)."""
        return self.sensordata[np.searchsorted(self.rows, rows)]

    def close(self) -> None:
        if self._thread is not None:
            self._thread.shutdown()
        self._pool.close()


class StepPhysics:
    """One MjData per row, stepped with `mj_step` in Python: what a closed loop reads between ticks.

    The solver's warm start is cleared every `chunk_steps` steps, as each rollout call starts
    cold, so on an open-loop gait this gives exactly the numbers of `RolloutPhysics`.
    """

    def __init__(self, model: mujoco.MjModel, state: np.ndarray, chunk_steps: int) -> None:
        self.model, self.chunk_steps = model, chunk_steps
        self.datas = [mujoco.MjData(model) for _ in range(state.shape[0])]
        for data, row in zip(self.datas, state):
            mujoco.mj_setState(model, data, row, FULL)
        self._nstate = state.shape[1]

    def start(self, rows: np.ndarray, c0: int, state: np.ndarray, control: np.ndarray) -> Future:
        states = np.zeros((rows.size, control.shape[1], self._nstate))
        for k, row in enumerate(rows):
            step_row(self.model, self.datas[row], control[k], states[k], cold_every=self.chunk_steps, c0=c0)
        done: Future = Future()
        done.set_result(states)
        return done

    def touch(self, rows: np.ndarray) -> np.ndarray:
        """Each row's sensor readings after its last step (all of the model's sensors)."""
        return np.stack([self.datas[row].sensordata for row in rows])


def step_row(model: mujoco.MjModel, data: mujoco.MjData, control: np.ndarray, states: np.ndarray,
             sensordata: np.ndarray | None = None, cold_every: int | None = None, c0: int = 0) -> None:
    """One row's chunk stepped in Python: control (steps, nu) in, each step's full state into
    `states` (steps, nstate) and, if given, its sensor readings into `sensordata`. `cold_every`:
    the solver's warm start cleared at every step c0 + s that is a multiple of it, as each rollout
    call starts cold (None: kept throughout, as a plain MuJoCo loop)."""
    for s in range(control.shape[0]):
        if cold_every is not None and (c0 + s) % cold_every == 0:
            data.qacc_warmstart[:] = 0.0
        data.ctrl[:] = control[s]
        mujoco.mj_step(model, data)
        mujoco.mj_getState(model, data, states[s], FULL)
        if sensordata is not None:
            sensordata[s] = data.sensordata
