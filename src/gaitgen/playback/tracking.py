"""CPG command against the simulated joint angle (the thesis' Fig. 3.5), for the report and the
frontal study: one replay, one plot."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitgen.plotting import pyplot
from gaitgen.results import Result
from gaitgen.sim.evaluate import Evaluator


@dataclass(frozen=True)
class Tracking:
    """A replay: commands and reached angles (ticks, joints) of the oscillated joints, time from
    the end of the settle, the full qpos per tick (NaN after a fall) and whether it fell."""

    time: np.ndarray
    joints: tuple[str, ...]
    command: np.ndarray
    angle: np.ndarray
    qpos: np.ndarray
    fell: bool
    settle_s: float

    @property
    def last_standing(self) -> int:
        """The last tick before a fall (the last tick if none)."""
        return int(np.flatnonzero(np.isfinite(self.qpos).all(axis=1))[-1])

    def error(self) -> dict[str, np.ndarray]:
        return {joint: self.angle[:, j] - self.command[:, j] for j, joint in enumerate(self.joints)}


def track(result: Result, seconds: float) -> Tracking:
    """Replay `seconds` after the settle; commands and the angles reached at the end of each tick."""
    robot = result.robot
    config = result.episode(seconds)
    evaluator = Evaluator(robot, result.gait, result.oscillator, config, workers=1)
    try:
        genes = result.genes[None]
        command = evaluator.commands(genes)[0][:, evaluator.joint_ids]
        traj = evaluator.trajectories(genes, keep_qpos=True)
    finally:
        evaluator.close()
    sub = robot.control_substeps
    qpos = traj.qpos[0, sub - 1 :: sub]
    angle = qpos[:, robot.qpos_index[evaluator.joint_ids]]
    time = (np.arange(command.shape[0]) - config.settle_ticks(robot)) * robot.biped.physics.control_period
    return Tracking(time, result.gait.joints, command, angle, qpos, bool(traj.fall_step[0] >= 0), config.settle_s)


def plot_tracking(tracking: Tracking, title: str, shown_s: float | None = None):
    """One panel a joint: command (dashed) and angle over the last `shown_s` standing (all if None)."""
    plt = pyplot()
    n = len(tracking.joints)
    side = (n + 1) // 2
    fig, axes = plt.subplots(side, 2 if n > 1 else 1, figsize=(12 if n > 1 else 6, 2.3 * side), sharex=True,
                             squeeze=False)
    end = tracking.last_standing
    first = 0 if shown_s is None else int(np.searchsorted(tracking.time, tracking.time[end] - shown_s))
    shown = slice(first, end + 1)
    for j, joint in enumerate(tracking.joints):
        ax = axes[j % side, j // side]
        ax.plot(tracking.time[shown], tracking.command[shown, j], "--", lw=1.2, label="CPG command")
        ax.plot(tracking.time[shown], tracking.angle[shown, j], lw=1.4, label="simulated angle")
        ax.set_title(joint, fontsize=9)
        ax.set_ylabel("rad")
        ax.grid(alpha=0.3)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    axes[0, 0].legend(fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("time after the settle (s)")
    fig.suptitle(title)
    fig.tight_layout()
    return fig
