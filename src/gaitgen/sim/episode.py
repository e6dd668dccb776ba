"""What one evaluation is: the timeline of an episode and how CPG output becomes servo commands.

Both evaluation paths (batched open loop and per step) use `CommandShaper`, so the commands
they send are the same numbers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitgen.robots import RobotModel


@dataclass(frozen=True)
class EpisodeConfig:
    """Timeline: settle (CPG blended in from the stand pose), then the scored episode.

    Physics runs in chunks of `chunk_s`: fallen candidates are dropped at chunk ends, and the
    constraint solver's warm start restarts there (in both paths, so they agree exactly).
    """

    episode_s: float = 10.0
    settle_s: float = 0.5
    chunk_s: float = 1.0

    def __post_init__(self) -> None:
        if not self.episode_s > 0:
            raise ValueError(f"episode must be > 0 s, got {self.episode_s}")
        if self.settle_s < 0 or not self.chunk_s > 0:
            raise ValueError("settle must be >= 0 s and chunk > 0 s")

    def ticks(self, robot: RobotModel) -> int:
        """Control ticks of settle + episode."""
        return int(round((self.settle_s + self.episode_s) / robot.biped.physics.control_period))

    def settle_ticks(self, robot: RobotModel) -> int:
        return int(round(self.settle_s / robot.biped.physics.control_period))

    def chunk_steps(self, robot: RobotModel) -> int:
        """Physics steps per chunk, a whole number of control ticks."""
        ticks = max(1, int(round(self.chunk_s / robot.biped.physics.control_period)))
        return ticks * robot.control_substeps


def blend_weight(time_s: float, settle_s: float) -> float:
    """0 -> 1 smoothstep over the settle period: the CPG takes over without a jerk."""
    if settle_s <= 0:
        return 1.0
    u = min(max(time_s / settle_s, 0.0), 1.0)
    return u * u * (3.0 - 2.0 * u)


class CommandShaper:
    """CPG targets (population, oscillators) -> servo commands (population, nu), one tick at a time.

    Joints outside the gait hold the stand pose; during settle the CPG is blended in; every
    command is clipped to the joint range and slewed at most max_speed per tick.
    """

    def __init__(self, robot: RobotModel, joint_ids: np.ndarray, population: int, settle_s: float) -> None:
        self.robot = robot
        self.joint_ids = joint_ids
        self.settle_s = settle_s
        self.stand = robot.stand_ctrl
        self.previous = np.tile(self.stand, (population, 1))

    def __call__(self, tick: int, cpg: np.ndarray) -> np.ndarray:
        weight = blend_weight(tick * self.robot.biped.physics.control_period, self.settle_s)
        wanted = np.tile(self.stand, (cpg.shape[0], 1))
        stand = self.stand[self.joint_ids]
        wanted[:, self.joint_ids] = stand + weight * (cpg - stand)
        self.previous = self.robot.limit_targets(wanted, self.previous)
        return self.previous

    def keep(self, rows: np.ndarray) -> None:
        """Drop candidates (the shaper's memory follows the live population)."""
        self.previous = self.previous[rows]
