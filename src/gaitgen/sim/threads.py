"""A batch's `mujoco.rollout` call split over threads, the calling thread doing one share itself.

The vector environment makes one short rollout call a control tick from its main thread, with the
environment's Python between the calls. `mujoco.rollout.Rollout(nthread=N)` wakes all N of its
worker threads for every call while the caller waits idle, and the workers sleep
again in the Python gap. Here the rows are cut into `threads` contiguous shares; the caller rolls
out the first on its own thread (`Rollout(nthread=0)`, which releases the GIL) while helper threads
roll out the others: the environment's steps ran about 1.5x faster so (docs/results.md,
"Throughput"; `python benchmarks/vector_env_physics.py`). The batched closed loop's one-tick calls
(`runner.RolloutPhysics(per_thread=True)`, made on the loop's own thread) are split the same way.
Each row's rollout starts from its own state, cold, whichever thread runs it: the same numbers as
one call on MuJoCo's pool (a test). So the shares can follow the threads' measured speeds: a helper
starts tens of microseconds after the caller and often runs slower (it slept through the Python
gap), and equal shares often left the caller waiting for it (`balanced_shares`).
Rows may live in models of different structures (a world with bumps has more geoms than the flat
floor), one batch for all of them: a thread's share makes one rollout call per structure in it, on
an MjData of that structure (one a thread and structure, made on first use), so the closed loop's
Python runs once a tick for every world, not once a structure.
"""

from __future__ import annotations

import queue
import threading
import time

import mujoco
import numpy as np
from mujoco import rollout

SMOOTHING = 0.1  # the weight of a call's timings in the running estimates of each thread's speed
REBALANCE = 10  # calls between new shares


def balanced_shares(rows: int, per_row: np.ndarray, delay: np.ndarray) -> np.ndarray:
    """Rows for each thread so that all end together: thread k starts `delay[k]` s after the call
    and takes `per_row[k]` s a row. The caller (thread 0) takes what rounding leaves; a thread given
    none (a batch of fewer rows than it would take well) keeps its estimates until it runs again."""
    speed = 1.0 / per_row
    end = (rows + (delay * speed).sum()) / speed.sum()  # the common end: sum_k (end - delay_k) speed_k = rows
    counts = np.clip(np.floor((end - delay) * speed), 0, rows).astype(int)
    counts[1:] = np.minimum(counts[1:], rows - np.cumsum(counts[1:]) + counts[1:])
    counts[0] = rows - counts[1:].sum()
    return counts


def structure(model: mujoco.MjModel) -> int:
    """The key `RolloutThreads` tells a model's structure by: its geom count (a world's bump field
    adds geoms; nothing else there changes a model's sizes)."""
    return model.ngeom


class RolloutThreads:
    """`rollout(models, ...)` on `threads` threads (an MjData each a model structure), the caller one of them."""

    def __init__(self, threads: int) -> None:
        if threads < 1:
            raise ValueError(f"threads must be >= 1, got {threads}")
        self.threads = threads
        self._rollouts = [rollout.Rollout(nthread=0) for _ in range(threads)]
        self._per_row = [1e-4] * threads  # running estimates: s a row, and a thread's start after the call
        self._delay = [0.0] * threads
        self._began, self._ended = [0.0] * threads, [0.0] * threads
        self._cut: dict[int, list[tuple[int, slice]]] = {}  # a batch size's shares, made anew every REBALANCE calls
        self._datas: dict[tuple[int, int], mujoco.MjData] = {}  # (thread, structure): its MjData
        self._calls = 0
        # a helper a share after the first: a job queue in, its outcome out (lighter than a Future a call)
        self._inboxes = [queue.SimpleQueue() for _ in range(threads - 1)]
        self._outboxes = [queue.SimpleQueue() for _ in range(threads - 1)]
        self._helpers = [threading.Thread(target=self._serve, args=(k,), name=f"rollout-{k + 1}", daemon=True)
                         for k in range(threads - 1)]
        for helper in self._helpers:
            helper.start()

    def _shares(self, rows: int) -> list[tuple[int, slice]]:
        shares = self._cut.get(rows)
        if shares is None:
            counts = balanced_shares(rows, np.array(self._per_row), np.array(self._delay))
            edges = np.concatenate([[0], np.cumsum(counts)])
            shares = self._cut[rows] = [(k, slice(int(a), int(b))) for k, (a, b) in enumerate(zip(edges, edges[1:]))
                                        if b > a]
        return shares

    def _learn(self, start: float, shares: list[tuple[int, slice]]) -> None:
        """Fold this call's timings into the estimates of each thread's speed and start (plain floats:
        a call is a few milliseconds)."""
        for k, rows in shares:
            per_row = (self._ended[k] - self._began[k]) / (rows.stop - rows.start)
            self._per_row[k] += SMOOTHING * (per_row - self._per_row[k])
            if k:
                self._delay[k] += SMOOTHING * (self._began[k] - start - self._delay[k])
        self._calls += 1
        if self._calls % REBALANCE == 0:
            self._cut.clear()

    def rollout(self, models: list[mujoco.MjModel], state: np.ndarray, control: np.ndarray, nstep: int,
                states: np.ndarray, sensordata: np.ndarray, structure: int | np.ndarray = 0) -> None:
        """Rows of `state` (rows, nstate) under `control` (rows, nstep, nu) for `nstep` steps into
        `states` (rows, nstep, nstate) and `sensordata` (rows, nstep, nsensordata), all C-contiguous.
        `structure`: a key of the rows' model structure (an int: one for all), or each row's (rows,),
        the rows of each structure next to each other (else a share makes a call per run of them);
        models under one key must agree in their sizes (they share a thread's MjData)."""
        if self._rollouts is None:
            raise RuntimeError("rollout threads closed")
        start = time.perf_counter()
        shares = self._shares(len(models))
        arrays = (models, state, control, nstep, states, sensordata, structure)
        for k, rows in shares:
            if k:
                self._inboxes[k - 1].put((k, rows, arrays))
        errors = []
        try:
            if shares and shares[0][0] == 0:
                self._share(*shares[0], *arrays)
        finally:  # the helpers' shares end before the arrays they write to are given back
            errors = [self._outboxes[k - 1].get() for k, _ in shares if k]
        for error in errors:
            if error is not None:
                raise error
        self._learn(start, shares)

    def _serve(self, helper: int) -> None:
        inbox, outbox = self._inboxes[helper], self._outboxes[helper]
        while (job := inbox.get()) is not None:
            k, rows, arrays = job
            try:
                self._share(k, rows, *arrays)
            except BaseException as error:  # handed to the caller, which raises it
                outbox.put(error)
            else:
                outbox.put(None)

    def _share(self, k: int, rows: slice, models, state, control, nstep, states, sensordata, structure) -> None:
        self._began[k] = time.perf_counter()
        for part, key in _runs(rows, structure):
            data = self._datas.get((k, key))
            if data is None:  # each thread its own keys: no two threads write one entry
                data = self._datas[(k, key)] = mujoco.MjData(models[part.start])
            self._rollouts[k].rollout(models[part], [data], state[part], control[part], nstep=nstep,
                                      skip_checks=True, state=states[part], sensordata=sensordata[part])
        self._ended[k] = time.perf_counter()

    def close(self) -> None:
        if self._rollouts is None:
            return
        for inbox in self._inboxes:
            inbox.put(None)
        for helper in self._helpers:
            helper.join()
        for pool in self._rollouts:
            pool.close()
        self._rollouts = None


def _runs(rows: slice, structure: int | np.ndarray) -> list[tuple[slice, int]]:
    """A share's rows as runs of one model structure each, with its key."""
    if isinstance(structure, (int, np.integer)):
        return [(rows, int(structure))]
    keys = structure[rows]
    cuts = [0, *(np.flatnonzero(keys[1:] != keys[:-1]) + 1).tolist(), len(keys)]
    return [(slice(rows.start + a, rows.start + b), int(keys[a])) for a, b in zip(cuts, cuts[1:])]
