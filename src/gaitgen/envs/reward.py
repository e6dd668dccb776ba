"""The reward: the Task's fitness paid out tick by tick, so an episode's rewards add up to it.

`sim.task.Task.score` scores a walk F = (d_target - 0.5 |d_side| - heading_weight |turn|) x
t_standing / T (a turn: (turn x heading change - drift_weight |d|) x t_standing / T), with the
displacements and the heading change measured from the reset pose to the episode's end or its
fall, and FAILED_FITNESS for failed physics. Every term but t_standing / T depends on the pose
now only, so it is a potential phi(pose): each tick pays phi's change, and the tick that ends the
episode pays phi x t_standing / T less what was paid before (a fall keeps the share of the
progress it stood for; a full episode has t_standing = T, so there it is phi's change too).
The rewards telescope: their sum is F, to rounding (a test compares it with `Task.score` of the
same commands, in MuJoCo again).

The fall rule and the failure checks are the `Recorder`'s (`sim.trajectories.Recorder.check`),
each physics step of the tick; the heading is unwrapped step by step as `sensing.posture.
heading_track` unwraps a whole episode, so a turn past pi counts.
"""

from __future__ import annotations

import numpy as np

from gaitgen.control.timeline import EpisodeConfig
from gaitgen.robots import RobotModel
from gaitgen.sensing.posture import heading
from gaitgen.sensing.state import StateLayout
from gaitgen.sim.task import FAILED_FITNESS, Task
from gaitgen.sim.trajectories import Recorder, Trajectories


def _unwrap_step(raw: np.ndarray, new: np.ndarray) -> np.ndarray:
    """The correction np.unwrap adds at `new` after `raw` (a multiple of 2 pi, 0 for a step below pi)."""
    dd = new - raw
    ddmod = np.mod(dd + np.pi, 2 * np.pi) - np.pi
    ddmod = np.where((ddmod == -np.pi) & (dd > 0), np.pi, ddmod)
    return np.where(np.abs(dd) < np.pi, 0.0, ddmod - dd)


class EpisodeScore:
    """Each row's potential and the tick's reward, from the physics states of one tick."""

    def __init__(self, robot: RobotModel, task: Task, config: EpisodeConfig, rows: int) -> None:
        self.task, self.substeps = task, robot.control_substeps
        self.dt = robot.model.opt.timestep
        self.steps = config.ticks(robot) * self.substeps  # the episode's physics steps, settle included
        self.settle_steps = config.settle_ticks(robot) * self.substeps
        self.episode = (self.steps - self.settle_steps) * self.dt  # T, as Task.score counts it
        self.start = robot.stand_qpos[:7].copy()  # the reset pose the displacements start from
        self.side = np.array([-task.target[1], task.target[0]])
        self.layout = StateLayout.of(robot.model)
        self._checks = Recorder(robot, task, Trajectories.empty(robot, 0, 0, 0, False))
        self._heading0 = float(heading(self.start[3:7]))
        self.raw = np.full(rows, self._heading0)  # the last heading read, wrapped
        self.unwrap = np.zeros(rows)  # the unwrapping's sum of corrections (np.unwrap's cumsum)
        self.potential = np.zeros(rows)
        self.terminated = np.zeros(rows, dtype=bool)  # the last tick fell or failed
        self.truncated = np.zeros(rows, dtype=bool)  # the last tick was the episode's last
        self.failed = np.zeros(rows, dtype=bool)

    @property
    def ended(self) -> np.ndarray:
        return self.terminated | self.truncated

    def restart(self, rows: np.ndarray) -> None:
        self.raw[rows], self.unwrap[rows], self.potential[rows] = self._heading0, 0.0, 0.0
        self.terminated[rows] = self.truncated[rows] = self.failed[rows] = False

    def tick(self, rows: np.ndarray, states: np.ndarray, ticks: np.ndarray) -> np.ndarray:
        """Rows `rows` ran tick `ticks` (rows,) into `states` (rows, substeps, nstate): their rewards
        (rows,); `terminated` (a fall, failed physics), `truncated` (the episode's end) and `potential` are updated."""
        c0 = ticks * self.substeps
        stops = self._checks.check(states, c0)  # each row's clock from its own tick
        first = np.minimum(stops.first, self.substeps - 1)  # the step the episode ends at, else the tick's last
        qpos = self.layout.qpos(states)
        phi = self._phi(rows, qpos, self._track(rows, qpos, first), first, c0, stops)
        truncated = c0 + self.substeps >= self.steps
        fell = stops.ended.any()
        if fell:
            truncated &= ~stops.ended
        potential, broken = phi, np.zeros(rows.size, dtype=bool)
        if fell or truncated.any():  # an episode ends: phi x t_standing / T (most ticks skip it)
            ended = stops.ended | truncated
            broken = stops.ended & stops.broken[np.arange(rows.size), first]
            last = c0 + first  # the physics step the tick ended at
            standing = np.clip((last + 1 - self.settle_steps) * self.dt, 0.0, self.episode)
            standing = np.where(stops.ended, standing, self.episode)
            potential = np.where(ended, phi * standing / self.episode, phi)
            potential = np.where(broken, FAILED_FITNESS, potential)
        reward = potential - self.potential[rows]
        self.potential[rows], self.failed[rows] = potential, broken
        self.terminated[rows], self.truncated[rows] = stops.ended, truncated
        return reward

    def _track(self, rows: np.ndarray, qpos: np.ndarray, first: np.ndarray) -> np.ndarray | None:
        """The unwrapped heading after each step of the tick (rows, substeps), the steps after the one
        the tick ended at holding that one's; None where the task does not weigh the heading."""
        if not (self.task.turn or self.task.heading_weight or self.task.sigma is not None):
            return None  # weighted 0: left out, exactly
        raw, unwrap = self.raw[rows], self.unwrap[rows]
        track = np.empty((rows.size, self.substeps))
        for j in range(self.substeps):  # each step's heading, up to the step it ends at
            now = heading(qpos[:, j, 3:7])
            counted = j <= first
            unwrap = np.where(counted, unwrap + _unwrap_step(raw, now), unwrap)
            raw = np.where(counted, now, raw)
            track[:, j] = raw + unwrap
        self.raw[rows], self.unwrap[rows] = raw, unwrap
        return track

    def _phi(self, rows: np.ndarray, qpos: np.ndarray, track: np.ndarray | None, first: np.ndarray, c0: np.ndarray,
             stops) -> np.ndarray:
        """The fitness before its t_standing / T, of the torso's pose at the tick's end and the heading change."""
        task, at = self.task, np.arange(rows.size)
        pose = qpos[at, first]
        turn = np.zeros(rows.size) if track is None else track[at, first] - self._heading0
        displacement = pose[:, :2] - self.start[:2]
        if task.turn:
            return task.turn * turn - task.drift_weight * np.linalg.norm(displacement, axis=1)
        d_target, d_side = displacement @ task.target, displacement @ self.side
        return d_target - 0.5 * np.abs(d_side) - task.heading_weight * np.abs(turn)
