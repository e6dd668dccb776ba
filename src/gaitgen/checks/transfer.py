"""The sim-to-sim check: a result's gait in MuJoCo (its replay) and in PyBullet, side by side.

The robot is the same table, the controller the same (`Result.controller`: an open-loop gait's
commands exactly the ones MuJoCo's evaluation sends, a closed-loop gait's feedback on PyBullet's
sensors under ALMemory's names), and both runs are scored by the same `Task`.
"""

from __future__ import annotations

from gaitgen.engines.pybullet.run import run
from gaitgen.playback.replay import replay
from gaitgen.results import Result
from gaitgen.sim.task import Metrics
from gaitgen.sim.trajectories import Trajectories

REPORTED = ("speed_mps", "distance_m", "drift_m", "fell", "fall_time_s", "heading_change_rad", "yaw_rate_rps",
            "failure")


def run_pybullet(result: Result, seconds: float) -> tuple[Metrics, Trajectories]:
    """The result's gait in PyBullet over its settle and `seconds`, scored by the result's Task (one row)."""
    robot = result.robot
    config = result.episode(seconds, result.walk_command)
    task = result.task(robot)
    traj = run(robot, result.controller(robot, config), config, task)
    return task.score(traj), traj


def engine_row(metrics: Metrics) -> dict:
    """One engine's figures, JSON-ready."""
    row = metrics.row(0)
    return {key: row[key] for key in REPORTED}


def transfer(result: Result, seconds: float) -> dict:
    """MuJoCo's replay and PyBullet's run of the same result, side by side (a walk engine on its
    default command in both: one way, as robustness and race walk it)."""
    mujoco_metrics, _ = replay(result, seconds, command=result.walk_command)
    pybullet_metrics, _ = run_pybullet(result, seconds)
    mj, bullet = engine_row(mujoco_metrics), engine_row(pybullet_metrics)
    figure = "yaw_rate_rps" if result.gait.turn else "speed_mps"  # what the gait is scored on
    ratio = bullet[figure] / mj[figure] if mj[figure] != 0 else None
    return {"mujoco": mj, "pybullet": bullet, "ratio_of": figure, "speed_ratio": ratio}
