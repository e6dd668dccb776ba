"""The walk engine's reward: its tracking fitness paid out as each scored window closes.

A walk engine's Task scores a command schedule (`sim.tracking.tracking_fitness`): per segment
that asks to move, exp(-sum(((v - c) / sigma)^2)) - exp(-sum((c / sigma)^2)) over its steady
window (v the torso's velocity in its own frame over the window, each step's displacement turned
into that step's heading), the mean over those segments, 0 for a window the robot did not stand
through, times the share of the episode it stood. Here the potential is the sum of the windows
closed so far over their number: a window pays its score at the tick it closes, and the tick that
ends the episode pays the potential x t_standing / T less what was paid, so the rewards add up to
the Task's fitness (a test runs the same commands through `Task.score`).

Each robot has its own schedule (drawn at its reset, as a generation's is); the environment
observes the command of the current tick.
"""

from __future__ import annotations

import numpy as np

from gaitgen.control.timeline import EpisodeConfig
from gaitgen.envs.reward import EpisodeScore
from gaitgen.gaits.command import command_at
from gaitgen.robots import RobotModel
from gaitgen.sim.task import Task
from gaitgen.sim.tracking import windows


class TrackingScore(EpisodeScore):
    """`EpisodeScore` for a walk engine: each row's schedule, its windows, and the sums they need."""

    def __init__(self, robot: RobotModel, task: Task, config: EpisodeConfig, rows: int) -> None:
        super().__init__(robot, task, config, rows)
        self.sigma = np.asarray(task.sigma, dtype=float)
        self.period = robot.biped.physics.control_period
        self.schedules: list[tuple] = [()] * rows
        self.commands = np.zeros((rows, config.ticks(robot), 3))  # each tick's command, a row's schedule
        self._spans: list[np.ndarray] = [np.empty((0, 2), dtype=int)] * rows  # (a, b) steps of each window
        self._wanted: list[np.ndarray] = [np.empty((0, 3))] * rows
        self._next = np.zeros(rows, dtype=int)  # each row's first window not yet closed
        self._done = np.zeros(rows)  # the closed windows' scores, summed
        self._sum = np.zeros((rows, self.steps + 1, 2))  # forward and left travel before each step
        self._head = np.zeros((rows, self.steps + 1))  # the heading before each step (after the one before)
        self._xy = np.zeros((rows, 2))  # the torso's floor position after the last step

    def set_schedule(self, row: int, schedule: tuple) -> None:
        """Row `row`'s schedule for its next episode (times from its start, the settle included)."""
        dt = self.dt
        spans = [s for s in windows(schedule, self.steps * dt, self.task.score_after_s) if any(schedule[s[0]][1:])]
        self.schedules[row] = schedule
        self.commands[row] = command_at(schedule, np.arange(self.commands.shape[1]) * self.period)
        self._spans[row] = np.array([(int(round(a / dt)), min(int(round(b / dt)), self.steps)) for _, a, b in spans],
                                    dtype=int).reshape(-1, 2)
        self._wanted[row] = np.array([schedule[k][1:] for k, _, _ in spans], dtype=float).reshape(-1, 3)

    def restart(self, rows: np.ndarray) -> None:
        super().restart(rows)
        self._next[rows], self._done[rows] = 0, 0.0
        self._sum[rows], self._head[rows] = 0.0, self._heading0
        self._xy[rows] = self.start[:2]

    def _phi(self, rows: np.ndarray, qpos: np.ndarray, track: np.ndarray | None, first: np.ndarray, c0: np.ndarray,
             stops) -> np.ndarray:
        xy = qpos[:, :, :2]
        step = np.diff(xy, axis=1, prepend=self._xy[rows][:, None])
        cos, sin = np.cos(track), np.sin(track)
        travel = np.stack([cos * step[..., 0] + sin * step[..., 1], -sin * step[..., 0] + cos * step[..., 1]], axis=2)
        phi = np.zeros(rows.size)
        for i, row in enumerate(rows):
            s0, n = int(c0[i]), int(first[i]) + 1  # the steps this tick counts
            self._sum[row, s0 + 1 : s0 + n + 1] = self._sum[row, s0] + np.cumsum(travel[i, :n], axis=0)
            self._head[row, s0 + 1 : s0 + n + 1] = track[i, :n]
            self._xy[row] = xy[i, n - 1]
            fell_at = s0 + n - 1 if stops.ended[i] else None  # a window closes only if the robot stood through it
            spans, closed = self._spans[row], self._next[row]
            while closed < len(spans) and spans[closed, 1] <= s0 + n and (fell_at is None or fell_at >= spans[closed, 1]):
                self._done[row] += self._score(row, closed)
                closed += 1
            self._next[row] = closed
            phi[i] = self._done[row] / len(spans) if len(spans) else 0.0
        return phi

    def _score(self, row: int, w: int) -> float:
        (a, b), wanted = self._spans[row][w], self._wanted[row][w]
        length = max((b - a) * self.dt, self.dt)
        velocity = np.empty(3)
        velocity[:2] = (self._sum[row, b] - self._sum[row, a]) / length
        velocity[2] = (self._head[row, b] - self._head[row, max(a - 1, 0) + 1]) / length
        error = (((velocity - wanted) / self.sigma) ** 2).sum()
        return float(np.exp(-error) - np.exp(-((wanted / self.sigma) ** 2).sum()))
