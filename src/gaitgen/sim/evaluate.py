"""One call from genes to metrics: decode, build the CPGs, command, simulate, score."""

from __future__ import annotations

import mujoco
import numpy as np

from gaitgen.gaits import Gait
from gaitgen.robots import RobotModel
from gaitgen.sim.engine import Engine, Trajectories, command_chunks
from gaitgen.sim.episode import EpisodeConfig
from gaitgen.sim.fitness import Metrics, score


class Evaluator:
    """Scores populations of one gait with one oscillator model on the local thread pool."""

    def __init__(self, robot: RobotModel, gait: Gait, oscillator: str, config: EpisodeConfig, workers: int) -> None:
        self.robot, self.gait, self.kind, self.config = robot, gait, oscillator, config
        self.codec = gait.codec(oscillator)
        self.joint_ids = robot.joint_ids(gait.joints)
        self.engine = Engine(robot, workers)
        self.steps_simulated = 0

    def close(self) -> None:
        self.engine.close()

    def commands(self, genes: np.ndarray, config: EpisodeConfig | None = None) -> np.ndarray:
        """Every tick's servo commands at once (the engine streams them; this is for plots and tests)."""
        return np.concatenate(list(self._command_chunks(genes, config or self.config)), axis=1)

    def _command_chunks(self, genes: np.ndarray, config: EpisodeConfig):
        oscillator = self.gait.oscillator(self.kind, self.codec.decode(genes))
        return command_chunks(self.robot, self.joint_ids, oscillator, config)

    def trajectories(self, genes: np.ndarray, config: EpisodeConfig | None = None, keep_qpos: bool = False) -> Trajectories:
        config = config or self.config
        genes = np.atleast_2d(genes)
        traj = self.engine.simulate(self._command_chunks(genes, config), config, keep_qpos=keep_qpos,
                                    population=genes.shape[0])
        self.steps_simulated += traj.steps_simulated
        return traj

    def score(self, traj: Trajectories) -> Metrics:
        return score(traj, self.gait.target_direction, mujoco.mj_getTotalmass(self.robot.model),
                     heading_weight=self.gait.heading_weight)

    def __call__(self, genes: np.ndarray, config: EpisodeConfig | None = None) -> Metrics:
        return self.score(self.trajectories(genes, config))
