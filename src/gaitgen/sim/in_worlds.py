"""A batch of candidates run in worlds (`sim.worlds`) through the one chunk loop.

`simulate(robot, worlds, config, task, commands=... | controllers=...)`: one episode per world, one
`Trajectories` row each. In open loop the worlds are grouped by model structure (bump count) and
push tick (a push is a chunk boundary), a group one rollout batch (a list of models where they
differ); a closed loop runs all its worlds as one batch, each structure's rows next to each other
(`threads.RolloutThreads` makes a rollout call a structure), so its Python runs once a tick for all
of them. A world's numbers do not depend on the others in the call, and the nominal world gives a
plain replay's numbers bit for bit (tests).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import Future

import mujoco
import numpy as np

from gaitgen.control.base import Controller
from gaitgen.control.timeline import EpisodeConfig
from gaitgen.robots import RobotModel
from gaitgen.sensing.state import StateSensors
from gaitgen.sim.closed_loop import CHECK_TICKS, ClosedLoop
from gaitgen.sim.engine import new_trajectories
from gaitgen.sim.runner import OpenLoop, RolloutPhysics, run_chunks
from gaitgen.sim.state import initial_states
from gaitgen.sim.task import Task
from gaitgen.sim.threads import structure
from gaitgen.sim.trajectories import Recorder, Trajectories
from gaitgen.sim.worlds import World, push_step


class WorldPhysics(RolloutPhysics):
    """Rows that each live in their own world: a list of models, the pushes applied to the state a
    chunk starts from, the controls delayed. Open loop: one model structure; a closed loop's may
    mix them (a bump field adds geoms), the rows of each structure next to each other."""

    def __init__(self, robot: RobotModel, models: list[mujoco.MjModel], worlds: Sequence[World],
                 push_steps: np.ndarray, workers: int, touch: bool, keep_warm: bool = False) -> None:
        # a closed loop (it reads the touch sensors) runs its one-tick chunks as `engine.closed_loop` does
        super().__init__(models[0], workers, sensors=touch, per_thread=touch, keep_warm=keep_warm)
        self.models, self._single = models, all(m is models[0] for m in models)
        self._structure = np.array([structure(m) for m in models])
        self._mixed = not (self._structure == self._structure[0]).all()
        if self._mixed and not touch:
            raise ValueError("an open loop's rows run in one rollout call: give them one model structure")
        self.push_steps, self._kick = push_steps, np.zeros((len(worlds), 3))
        for row, (world, model) in enumerate(zip(worlds, models)):
            if world.push is not None:
                dv = world.push.impulse_Ns / mujoco.mj_getTotalmass(model)
                self._kick[row, :2] = dv * np.cos(world.push.direction_rad), dv * np.sin(world.push.direction_rad)
        self._qvel = 1 + robot.model.nq  # a free joint's first three velocities: linear, world frame
        self._delay = np.array([w.delay_ticks * robot.control_substeps for w in worlds])
        self._queue = {d: np.tile(robot.stand_ctrl, (len(worlds), d, 1)) for d in set(self._delay) if d > 0}

    def start(self, rows: np.ndarray, c0: int, state: np.ndarray, control: np.ndarray) -> Future:
        pushed = self.push_steps[rows] == c0
        if pushed.any():
            state = state.copy()
            state[pushed, self._qvel : self._qvel + 3] += self._kick[rows[pushed]]
        if self._queue:
            control = control.copy()
            for d, queue in self._queue.items():
                hit = self._delay[rows] == d
                full = np.concatenate([queue[rows[hit]], control[hit]], axis=1)
                control[hit], queue[rows[hit]] = full[:, : control.shape[1]], full[:, control.shape[1] :]
        return super().start(rows, c0, state, control)

    def model_for(self, rows: np.ndarray):
        return self.models[0] if self._single else [self.models[r] for r in rows]

    def structure_for(self, rows: np.ndarray) -> int | np.ndarray:
        return self._structure[rows] if self._mixed else int(self._structure[0])


def simulate(robot: RobotModel, worlds: Sequence[World], config: EpisodeConfig, task: Task,
             commands: np.ndarray | None = None, controllers: Callable[[np.ndarray], Controller] | None = None,
             workers: int = 1,
             keep_qpos: bool = False) -> Trajectories:
    """One episode per world: open-loop `commands` ((ticks, nu) for all, or one row per world) or
    `controllers(rows)`, the controller of the robots in those worlds (rows index `worlds`; they say
    which candidate each world's robot is); one `Trajectories` row per world, in order."""
    if (commands is None) == (controllers is None):
        raise ValueError("give commands (open loop) or controllers (closed loop)")
    loop = controllers
    if commands is not None:
        commands = np.broadcast_to(commands, (len(worlds), *commands.shape[-2:]))
    models: dict[World, mujoco.MjModel] = {}
    steps = np.array([push_step(robot, world, config) for world in worlds])
    # rows that run as one batch: in open loop, models of one structure and one push step (a push
    # is a chunk boundary, which starts the solver cold; every tick of a closed loop is one anyway);
    # a closed loop's worlds all in one (its Python once a tick), each structure's rows together
    groups: dict[tuple[int, int, bool], list[int]] = {}
    for row, world in enumerate(worlds):
        if (key := world.physical()) not in models:
            models[key] = world.model(robot, sensors=loop is not None)
        group = (structure(models[key]), int(steps[row])) if loop is None else (0, 0)
        groups.setdefault((*group, world.warm_start), []).append(row)
    if loop is not None:
        for rows in groups.values():
            rows.sort(key=lambda r: structure(models[worlds[r].physical()]))  # stable: in order within a structure
    whole = new_trajectories(robot, len(worlds), config, keep_qpos)
    for (_, step, warm), rows in groups.items():
        part = new_trajectories(robot, len(rows), config, keep_qpos)
        physics = WorldPhysics(robot, [models[worlds[r].physical()] for r in rows], [worlds[r] for r in rows],
                               steps[rows], workers, touch=loop is not None, keep_warm=warm)
        try:
            state = initial_states(robot, len(rows), [worlds[r].start for r in rows])
            per_chunk = config.chunk_steps(robot) // robot.control_substeps
            source = (OpenLoop(_chunks(commands[rows], per_chunk, step // robot.control_substeps)) if loop is None
                      else _closed_source(robot, controllers(np.array(rows)), config, physics, state))
            recorder = Recorder(robot, task, part, 1 if loop is None else CHECK_TICKS)
            part.steps_simulated = run_chunks(physics, state, source, recorder, robot.control_substeps)
        finally:
            physics.close()
        _store(whole, part, np.array(rows))
    return whole


def _chunks(commands: np.ndarray, per_chunk: int, push_tick: int):
    """Whole-episode commands in chunks of `per_chunk` ticks, with one more boundary at the push tick."""
    edges = sorted(set(range(0, commands.shape[1], per_chunk)) | ({push_tick} & set(range(commands.shape[1]))))
    for t0, t1 in zip(edges, edges[1:] + [commands.shape[1]]):
        yield commands[:, t0:t1]


def _closed_source(robot: RobotModel, controller: Controller, config: EpisodeConfig, physics: WorldPhysics,
                   state: np.ndarray) -> ClosedLoop:
    """`engine.closed_loop`'s source on this group's physics: each row's first readings those of the
    reset pose in its own world (the FSRs weigh its masses on its slope)."""
    sensors = StateSensors(robot, physics.models[0])
    return ClosedLoop(robot, controller, config, sensors, physics.touch, sensors.at_rest(physics.models, state))


def _store(whole: Trajectories, part: Trajectories, rows: np.ndarray) -> None:
    for name in ("torso", "power", "fall_step", "qpos", "chunk_state", "chunk_step"):
        if getattr(whole, name) is not None:
            getattr(whole, name)[rows] = getattr(part, name)
    for row, failure in zip(rows, part.failure):
        whole.failure[row] = failure
    whole.steps_simulated += part.steps_simulated
