"""Replaying a result file: the evaluation engine on one candidate, any episode length."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from gaitgen.control.base import Recorded
from gaitgen.results import Result
from gaitgen.sensing.posture import heading
from gaitgen.sensing.sensors import torso_angles
from gaitgen.sim.engine import closed_loop
from gaitgen.sim.evaluate import Evaluator
from gaitgen.sim.in_worlds import simulate
from gaitgen.sim.render import frame_stride
from gaitgen.sim.task import Metrics
from gaitgen.sim.trajectories import Trajectories
from gaitgen.sim.trials import summary, trial_worlds
from gaitgen.storage import atomic_write


def replay(result: Result, seconds: float, keep_qpos: bool = False, command=None) -> tuple[Metrics, Trajectories]:
    """Metrics (and the trajectories) of the result's gait over `seconds` of episode (a walk engine on its
    validation schedule, or on one `command` throughout). A trained policy (`envs.policy`) runs its
    controller in the closed loop; `Trajectories.steps_simulated` is the budget either spent."""
    if result.kind == "policy":
        config, task = result.episode(seconds, command), result.task(result.robot)
        traj = closed_loop(result.robot, result.controller(result.robot, config), config, task, keep_qpos=keep_qpos)
        return task.score(traj, config.commands), traj
    evaluator = Evaluator(result.robot, result.gait, result.oscillator, result.episode(seconds, command), workers=1)
    try:
        traj = evaluator.trajectories(result.genes[None], keep_qpos=keep_qpos)
        return evaluator.score(traj), traj
    finally:
        evaluator.close()


def replay_trials(result: Result, seconds: float, count: int, seed: int, workers: int = 2, command=None) -> dict:
    """The result from `count` perturbed starts over `seconds` (`sim.trials`: joint angles + N(0, 1e-4
    rad) drawn from (seed, k), the last with the solver's warm start kept): survived, and the median
    and minimum of speed, yaw rate and fitness."""
    if result.kind == "policy":
        config, task, robot = result.episode(seconds, command), result.task(result.robot), result.robot
        traj = simulate(robot, list(trial_worlds(count, [seed])), config, task, workers=workers,
                        controllers=lambda rows: result.controller(robot, config, len(rows)))
        return {**summary(task.score(traj, config.commands)), "trial_seed": seed}
    evaluator = Evaluator(result.robot, result.gait, result.oscillator, result.episode(seconds, command), workers=workers)
    try:
        return {**summary(evaluator.trials(result.genes, seconds, count, [seed])), "trial_seed": seed}
    finally:
        evaluator.close()


def replay_commands(result: Result, seconds: float, command=None) -> tuple[Metrics, Trajectories, np.ndarray]:
    """`replay` keeping every qpos, and the servo commands of the gait's joints per tick (ticks, joints):
    made ahead for an open-loop gait, recorded as they were sent for one with feedback."""
    evaluator = Evaluator(result.robot, result.gait, result.oscillator, result.episode(seconds, command), workers=1)
    try:
        genes = result.genes[None]
        if result.gait.closed_loop:  # its commands depend on its readings: kept as the loop sends them
            config = evaluator.config
            recorded = Recorded(evaluator.controller(genes, config))
            traj = closed_loop(result.robot, recorded, config, evaluator.task, keep_qpos=True)
            return evaluator.score(traj), traj, np.stack(recorded.sent)[:, 0, evaluator.joint_ids]
        traj = evaluator.trajectories(genes, keep_qpos=True)
        return evaluator.score(traj), traj, evaluator.commands(genes)[0][:, evaluator.joint_ids]
    finally:
        evaluator.close()


def tick_table(result: Result, traj: Trajectories, commands: np.ndarray) -> tuple[list[str], np.ndarray]:
    """One row per control tick up to the fall (or the end): the columns' names and values.

    A row is the command sent during the tick and the state at the tick's end; the tick in
    which the robot fell ends at the fall's step, so the last row's x and t are those the
    metrics score (distance, fall time). t_s counts from the end of the settle (negative before).
    """
    robot = result.robot
    sub = robot.control_substeps
    qpos = traj.qpos[0]
    ticks = min(len(commands), qpos.shape[0] // sub)
    finite = np.isfinite(qpos[: ticks * sub]).all(axis=1).reshape(ticks, sub)
    rows = np.flatnonzero(finite.any(axis=1))
    step = rows * sub + (sub - 1 - np.argmax(finite[rows, ::-1], axis=1))  # the last finite step of each tick
    q = qpos[step]
    time = (step + 1 - traj.settle_steps) * traj.timestep
    joints = result.gait.joints
    angles = q[:, robot.qpos_index[robot.joint_ids(joints)]]
    columns = ["t_s", "x_m", "y_m", "z_m", "yaw_rad", "roll_rad", "pitch_rad"]
    roll, pitch, _ = torso_angles(q[:, 3:7].T)  # as the IMU's AngleX and AngleY read them (pitch > 0: leaning forward)
    series = [time, q[:, 0], q[:, 1], q[:, 2], heading(q[:, 3:7]), roll, pitch]
    for j, joint in enumerate(joints):
        columns += [f"{joint}_command_rad", f"{joint}_angle_rad"]
        series += [commands[rows, j], angles[:, j]]
    return columns, np.column_stack(series)


def write_csv(path: Path, columns: list[str], data: np.ndarray) -> None:
    text = io.StringIO()
    np.savetxt(text, data, delimiter=",", header=",".join(columns), comments="", fmt="%.9g")
    atomic_write(path, text.getvalue().encode())


def torso_pitch_deg(traj: Trajectories, row: int = 0) -> list[float] | None:
    """The torso's pitch after the settle, up to the fall: its 5th percentile, median and 95th, degrees
    (> 0 leans forward, as the IMU's AngleY); how far a walk leans into its steps. None: no step."""
    quats = traj.torso[row, traj.settle_steps :, 3:7]
    quats = quats[np.isfinite(quats).all(axis=1)]
    if not len(quats):
        return None
    pitch = np.degrees(torso_angles(quats.T)[1])
    return [float(v) for v in np.percentile(pitch, [5, 50, 95])]


def video_frames(traj: Trajectories, row: int = 0) -> list[np.ndarray]:
    """A row's qpos samples at the video's frame rate, up to the fall (or the end)."""
    samples = traj.qpos[row][:: frame_stride(traj.timestep)]
    return [q for q in samples if np.isfinite(q).all()]
