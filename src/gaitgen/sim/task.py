"""The task: what a walk is scored on and when an episode ends (dm_control's split: physics apart).

One `Task` owns the target direction, the heading weight, the robot's mass and the fall rule;
evaluation, replay and race all score through it, so a lane of a race scores as its replay.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import mujoco
import numpy as np

from gaitgen.robots import RobotModel
from gaitgen.sensing.posture import fallen, heading_track
from gaitgen.sim.tracking import SETTLE_S, tracking_fitness

FAILED_FITNESS = -1.0  # below any robot that merely fell (those score about 0 or more)
METRICS = (
    "fitness", "speed_mps", "distance_m", "drift_m", "fell", "fall_time_s", "standing_s",
    "heading_change_rad", "yaw_rate_rps", "height_oscillation_m", "energy_j", "cost_of_transport",
)
FORWARD = (1.0, 0.0)


@dataclass(frozen=True)
class Metrics:
    """One array per metric, (population,). fall_time_s is NaN where the robot did not fall."""

    fitness: np.ndarray
    speed_mps: np.ndarray
    distance_m: np.ndarray
    drift_m: np.ndarray
    fell: np.ndarray
    fall_time_s: np.ndarray
    standing_s: np.ndarray
    heading_change_rad: np.ndarray
    yaw_rate_rps: np.ndarray
    height_oscillation_m: np.ndarray
    energy_j: np.ndarray
    cost_of_transport: np.ndarray
    failure: tuple[str | None, ...]

    def row(self, i: int) -> dict:
        """Candidate i as plain JSON values (None for no fall time)."""
        out = {}
        for name in METRICS:
            value = getattr(self, name)[i]
            if name == "fell":
                out[name] = bool(value)
            elif name == "fall_time_s":
                out[name] = None if np.isnan(value) else float(value)
            else:
                out[name] = float(value)
        out["failure"] = self.failure[i]
        return out


@dataclass(frozen=True)
class Task:
    """Walk along `target`: F = (d_target - 0.5 |d_side| - heading_weight |turn|) * t_standing / T;
    or, for a turning gait (`turn` +1 left, -1 right), F = (turn x yaw - drift_weight |d|) * t_standing / T;
    or, for a walk engine scored on a command schedule, how well it tracked it (`sim.tracking`)."""

    target: np.ndarray  # unit (x, y) direction on the floor
    mass_kg: float
    stand_height: float
    heading_weight: float = 0.0  # m per radian of heading change (0: the thesis' fitness)
    gravity: float = 9.81
    turn: float = 0.0  # +1: scored on turning left, -1 right, 0: on travel along target
    drift_weight: float = 0.0  # a turning gait's penalty, rad per m of travel
    sigma: tuple[float, float, float] | None = None  # a walk engine's tracking widths (its [command] sigma)
    score_after_s: float = SETTLE_S  # a walk engine's unscored start of each segment ([command] score_after_s)

    @classmethod
    def of(cls, robot: RobotModel, target=FORWARD, heading_weight: float = 0.0, turn: float = 0.0,
           drift_weight: float = 0.0) -> Task:
        direction = np.asarray(target, dtype=float)
        return cls(direction / np.linalg.norm(direction), float(mujoco.mj_getTotalmass(robot.model)),
                   robot.stand_height, heading_weight, float(-robot.model.opt.gravity[2]), turn, drift_weight)

    @classmethod
    def for_gait(cls, robot: RobotModel, gait) -> Task:
        task = cls.of(robot, gait.target, gait.heading_weight, gait.turn, gait.drift_weight)
        return task if gait.command is None else dataclasses.replace(task, sigma=tuple(gait.command.sigma),
                                                                    score_after_s=gait.command.score_after_s)

    def fallen(self, height: np.ndarray, quat: np.ndarray) -> np.ndarray:
        return fallen(height, quat, self.stand_height)

    def score(self, traj, commands=()) -> Metrics:
        """Metrics of `Trajectories`, with displacements measured at the end or at the fall; a walk
        engine's fitness is its tracking of `commands` (the episode's schedule) when given.

        Displacements are of the torso on the floor from the reset pose; T and t_standing count
        the episode after the settle period; turn is the torso's heading change (rad). Sideways
        gaits drift in heading, which a 10 s episode barely sees in d_side but a 30 s walk does.
        A failed simulation scores FAILED_FITNESS.
        """
        population, steps, _ = traj.torso.shape
        dt = traj.timestep
        episode = (steps - traj.settle_steps) * dt
        fell = traj.fall_step >= 0
        last = np.where(fell, traj.fall_step, steps - 1)
        end = _last_finite(traj.torso, last)  # a failed step is NaN, so step back one
        final = traj.torso[np.arange(population), end]
        start = traj.start
        displacement = final[:, :2] - start[:2]
        side = np.array([-self.target[1], self.target[0]])
        d_target = displacement @ self.target
        d_side = displacement @ side
        standing = np.clip((last + 1 - traj.settle_steps) * dt, 0.0, episode)
        standing = np.where(fell, standing, episode)
        track = heading_track(start[3:7], traj.torso[:, :, 3:7])  # unwrapped: a turn passes pi
        turn = track[np.arange(population), end + 1] - track[:, 0]
        travelled = np.linalg.norm(displacement, axis=1)
        if self.turn:
            fitness = (self.turn * turn - self.drift_weight * travelled) * standing / episode
        else:
            fitness = (d_target - 0.5 * np.abs(d_side) - self.heading_weight * np.abs(turn)) * standing / episode
        if self.sigma is not None and commands:
            fitness = tracking_fitness(traj, commands, self.sigma, standing / episode, self.score_after_s)
        failed = np.array([f is not None for f in traj.failure])
        fitness = np.where(failed, FAILED_FITNESS, fitness)

        steps_index = np.arange(steps)[None, :]
        in_episode = (steps_index >= traj.settle_steps) & (steps_index <= end[:, None])
        height = np.where(in_episode, traj.torso[:, :, 2], np.nan)
        counted = in_episode.sum(axis=1)
        mean_height = np.nansum(height, axis=1) / np.maximum(counted, 1)
        oscillation = np.sqrt(np.nansum((height - mean_height[:, None]) ** 2, axis=1) / np.maximum(counted, 1))
        energy = (traj.power * in_episode).sum(axis=1) * dt
        return Metrics(
            fitness=fitness,
            speed_mps=np.where(standing > 0, d_target / np.maximum(standing, dt), 0.0),
            distance_m=d_target,
            drift_m=np.abs(d_side),
            fell=fell & ~failed,
            fall_time_s=np.where(fell, np.maximum((traj.fall_step + 1 - traj.settle_steps) * dt, 0.0), np.nan),
            standing_s=standing,
            heading_change_rad=turn,
            yaw_rate_rps=np.where(standing > 0, turn / np.maximum(standing, dt), 0.0),
            height_oscillation_m=np.nan_to_num(oscillation),
            energy_j=energy,
            cost_of_transport=energy / (self.mass_kg * self.gravity * np.maximum(travelled, 1e-3)),
            failure=tuple(traj.failure),
        )


def _last_finite(torso: np.ndarray, last: np.ndarray) -> np.ndarray:
    """Index of the last finite torso sample at or before `last` (0 if none)."""
    finite = np.isfinite(torso[:, :, 0])
    upto = np.arange(torso.shape[1])[None, :] <= last[:, None]
    candidates = np.where(finite & upto, np.arange(torso.shape[1])[None, :], -1)
    return np.maximum(candidates.max(axis=1), 0)
