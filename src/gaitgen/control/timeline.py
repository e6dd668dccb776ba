"""The timeline of an episode: settle (the CPG blended in from the stand pose), then the scored part,
and the CPG's tau schedule over it (a gait's [sprint] table)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from gaitgen.cpg.base import smoothstep
from gaitgen.robots import RobotModel

VALIDATION_S = 600.0  # a command gait's validation schedule covers this long (a longer episode holds its last command)


@dataclass(frozen=True)
class EpisodeConfig:
    """Settle, then the scored episode, the physics run in chunks of `chunk_s`.

    Fallen candidates are dropped at chunk ends, and the constraint solver's warm start restarts
    there (in every path, so they agree exactly).

    `tau_factors`: the CPG's tau is its gene times factor k in segment k of len(tau_factors)
    equal segments of the episode after the settle (the settle runs at the first factor); ()
    keeps tau constant. It is the one schedule every path applies (`control.shaping.scheduled`):
    evaluation, validation, replay, a deploy's plan and the sprint experiment.

    `commands`: a walk engine's command schedule (`gaits.command`), segments from t = 0 (the
    settle included); a gait with a [command] box runs its validation schedule unless given one.
    """

    episode_s: float = 10.0
    settle_s: float = 0.5
    chunk_s: float = 1.0
    tau_factors: tuple[float, ...] = ()
    commands: tuple[tuple[float, float, float, float], ...] = ()  # a walk engine's (start_s, vx, vy, yaw) segments

    def __post_init__(self) -> None:
        if not self.episode_s > 0:
            raise ValueError(f"episode must be > 0 s, got {self.episode_s}")
        if self.settle_s < 0 or not self.chunk_s > 0:
            raise ValueError("settle must be >= 0 s and chunk > 0 s")
        if not all(f > 0 for f in self.tau_factors):
            raise ValueError(f"tau factors must be > 0, got {self.tau_factors}")

    def for_gait(self, gait) -> EpisodeConfig:
        """This timeline for a gait: its [sprint] schedule and a command gait's validation schedule,
        unless this one already has its own."""
        config = self
        if gait.sprint and not config.tau_factors:
            config = dataclasses.replace(config, tau_factors=tuple(gait.sprint))
        if gait.command is not None and not config.commands:
            seconds = max(config.settle_s + config.episode_s, VALIDATION_S)  # one prefix for any episode length
            config = dataclasses.replace(config, commands=gait.command.validation(seconds))
        return config

    def segment_ticks(self, robot: RobotModel) -> np.ndarray:
        """The segment of each control tick (0 during the settle), (ticks,)."""
        ticks, settle = self.ticks(robot), self.settle_ticks(robot)
        count = max(1, len(self.tau_factors))
        return np.clip((np.arange(ticks) - settle) * count // max(ticks - settle, 1), 0, count - 1)

    def tau_factor_ticks(self, robot: RobotModel) -> np.ndarray | None:
        """The tau factor of the CPG step after each control tick, (ticks,); None for a constant tau."""
        if not self.tau_factors:
            return None
        return np.asarray(self.tau_factors, dtype=float)[self.segment_ticks(robot)]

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
    """0 -> 1 over the settle period: the CPG takes over without a jerk."""
    return 1.0 if settle_s <= 0 else smoothstep(time_s / settle_s)
