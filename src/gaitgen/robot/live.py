"""One robot's gait tick by tick from live sensor readings: what `deploy` runs against a Nao's
ALMemory and `playback.transfer` against PyBullet's sensors.

    gait = LiveGait(result, robot, config, keys)  # keys: the ALMemory names of the readings given
    command = gait.command(k, readings)           # (nu,) servo command of tick k

The CPG on the episode's tau schedule through `CommandShaper`, and for a closed-loop gait first
the simulation's own feedback code (`control.feedback.GaitFeedback`) on the tick's readings, in the
order of `sim.closed_loop.ClosedLoop.next`: feedback (the contact pull as the CPG's input s and
the reflexes' command offsets), the CPG's step with that s (none before the first command), the
shaped command. An open-loop gait ignores the readings: its commands are `Result.commands`'.
"""

from __future__ import annotations

import numpy as np

from gaitgen.results import Result
from gaitgen.robots import RobotModel
from gaitgen.control.shaping import CommandShaper, scheduled
from gaitgen.control.feedback import GaitFeedback
from gaitgen.control.timeline import EpisodeConfig


class LiveGait:
    def __init__(self, result: Result, robot: RobotModel, config: EpisodeConfig, keys: tuple[str, ...]) -> None:
        self.cpg = scheduled(result.cpg(), config, robot)
        self.dt = robot.biped.physics.control_period
        self.shaper = CommandShaper(robot, result.joint_ids(robot), 1, config.settle_s)
        self.keys = tuple(keys)
        self.feedback = None
        if result.gait.closed_loop:  # looks its keys up in `keys`: one it needs and is not given fails here
            params = result.genome.decode(result.genes[None])
            self.feedback = GaitFeedback(result.gait, params, robot, self.keys)

    def command(self, k: int, readings: np.ndarray) -> np.ndarray:
        """Tick k's command (every motor) from that tick's readings (in `keys` order)."""
        if self.feedback is None:
            s, offset = None, None
        else:
            s, offset = self.feedback(np.asarray(readings, dtype=float)[None], self.cpg)
        if k > 0:
            self.cpg.step(self.dt, s)
        return self.shaper(k, self.cpg.targets(), offset)[0]
