"""A batch's `mujoco.rollout` call split over threads, the calling thread doing one share itself.

The vector environment makes one short rollout call a control tick from its main thread, with the
environment's Python between the calls. `mujoco.rollout.Rollout(nthread=N)` wakes all N of its
worker threads for every call while the caller waits (spinning on the tasks), and the workers sleep
again in the Python gap. Here the rows are cut into `threads` contiguous shares; the caller rolls
out the first on its own thread (`Rollout(nthread=0)`, which releases the GIL) while helper threads
roll out the others: the environment's steps ran about 1.5x faster so (docs/results.md,
"Throughput"; `python benchmarks/vector_env_physics.py`). The batched closed loop keeps MuJoCo's
pool, called from its physics thread: there the split ran as fast at 32 robots and slower at 64.
Each row's rollout starts from its own state, cold, whichever thread runs it: the same numbers as
one call on MuJoCo's pool (a test).
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import mujoco
import numpy as np
from mujoco import rollout


class RolloutThreads:
    """`rollout(models, datas, ...)` on `threads` threads (one MjData each), the caller one of them."""

    def __init__(self, threads: int) -> None:
        if threads < 1:
            raise ValueError(f"threads must be >= 1, got {threads}")
        self.threads = threads
        self._rollouts = [rollout.Rollout(nthread=0) for _ in range(threads)]
        self._helpers = ThreadPoolExecutor(threads - 1, thread_name_prefix="rollout") if threads > 1 else None

    def rollout(self, models: list[mujoco.MjModel], datas: list[mujoco.MjData], state: np.ndarray,
                control: np.ndarray, nstep: int, states: np.ndarray, sensordata: np.ndarray) -> None:
        """Rows of `state` (rows, nstate) under `control` (rows, nstep, nu) for `nstep` steps into
        `states` (rows, nstep, nstate) and `sensordata` (rows, nstep, nsensordata), all C-contiguous."""
        edges = np.linspace(0, len(models), self.threads + 1).round().astype(int)
        shares = [(k, slice(a, b)) for k, (a, b) in enumerate(zip(edges, edges[1:])) if b > a]
        pending = [self._helpers.submit(self._share, k, rows, models, datas, state, control, nstep, states, sensordata)
                   for k, rows in shares[1:]] if self._helpers else []
        try:
            if shares:
                self._share(*shares[0], models, datas, state, control, nstep, states, sensordata)
        finally:  # the helpers' shares end before the arrays they write to are given back
            for done in pending:
                done.result()

    def _share(self, k: int, rows: slice, models, datas, state, control, nstep, states, sensordata) -> None:
        self._rollouts[k].rollout(models[rows], [datas[k]], state[rows], control[rows], nstep=nstep,
                                  skip_checks=True, state=states[rows], sensordata=sensordata[rows])

    def close(self) -> None:
        if self._helpers is not None:
            self._helpers.shutdown()
            self._helpers = None
        for pool in self._rollouts:
            pool.close()
