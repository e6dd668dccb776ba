"""Thesis Fig. 3.2 / Table 3.1: the Nao's two ShoulderPitch joints driven by two coupled oscillators.

The two cases (velocity coupling b > 0 to lock in phase, b < 0 for anti-phase) run as one
population of two robots; every other joint holds the stand pose. The oscillators start
START_PHASES apart (neither 0 nor pi), so a lock is the coupling's doing, not the start's. The
phase difference is measured on the simulated joint angles (qpos) over the last half of the
episode, after the servos have filtered the CPG output; the CPG's own lag is reported beside it.

The arm servos are slow (damping about 1 N m s/rad against 1.33 N m of torque), so the defaults
(period 2 pi 0.3 = 1.9 s, 0.35 rad) keep the peak speed near 1.2 rad/s, which they can follow.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gaitgen.cpg import Connection, LimitCycle, NetworkSpec, amplitude, phase_difference
from gaitgen.errors import UsageError
from gaitgen.experiments.base import Experiment
from gaitgen.options import positive

JOINTS = ("LShoulderPitch", "RShoulderPitch")
CASES = ("in_phase", "anti_phase")
START_PHASES = (0.0, 2.0)
MEASURED_FRACTION = 0.5


@dataclass(frozen=True)
class ArmRun:
    """One robot per case: time (ticks,), CPG command and simulated angle, each (case, ticks, joint)."""

    time: np.ndarray
    command: np.ndarray
    angle: np.ndarray
    fell: np.ndarray


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--tau", type=positive(float, "--tau", 10.0), default=0.3, help="time constant tau, s (period 2 pi tau; default 0.3)")
    parser.add_argument("--amplitude", type=positive(float, "--amplitude", 2.0), default=0.35, help="swing amplitude sqrt(E), rad (default 0.35)")
    parser.add_argument("--coupling", type=positive(float, "--coupling", 10.0), default=0.5, help="|b| of the shoulder-shoulder connection (default 0.5)")
    parser.add_argument("--alpha", type=positive(float, "--alpha", 100.0), default=1.0, help="convergence rate alpha (default 1)")
    parser.add_argument("--seconds", type=positive(float, "--seconds", 600.0), default=20.0, help="episode length after the settle, s (default 20)")


def run(args: argparse.Namespace, out_dir: Path) -> dict[str, Any]:
    if not args.seconds * MEASURED_FRACTION >= 3 * 2 * np.pi * args.tau:
        raise UsageError(f"--seconds {args.seconds} is too short: the measured last half must hold 3 periods")
    from gaitgen.robots import DEFAULT_ROBOT, load

    robot = load(DEFAULT_ROBOT)  # the experiment of the thesis' robot
    result = _simulate(robot, args)
    dt = robot.biped.physics.control_period
    measured = slice(int(result.time.size * (1 - MEASURED_FRACTION)), None)
    if result.fell.any():
        raise UsageError(f"the robot fell in case {CASES[int(np.argmax(result.fell))]}: lower --amplitude or raise --tau")
    simulated = [abs(phase_difference(a[measured, 1], a[measured, 0], dt)) for a in result.angle]
    commanded = [abs(phase_difference(c[measured, 1], c[measured, 0], dt)) for c in result.command]
    tracking = [amplitude(a[measured, 0]) / amplitude(c[measured, 0]) for a, c in zip(result.angle, result.command)]

    _write_csv(out_dir / "arm_sync.csv", result)
    _plot(out_dir / "arm_sync.png", result, simulated, args)
    summary: dict[str, Any] = {f"{case}_rad": float(lag) for case, lag in zip(CASES, simulated)}
    summary.update({f"{case}_cpg_rad": float(lag) for case, lag in zip(CASES, commanded)})
    summary.update(
        amplitude_ratio=float(np.mean(tracking)),
        period_s=float(2 * np.pi * args.tau),
        measured_s=float(result.time[-1] - result.time[measured][0]),
    )
    return summary


def _simulate(robot, args: argparse.Namespace) -> ArmRun:
    from gaitgen.control.gait import open_loop_commands
    from gaitgen.control.timeline import EpisodeConfig
    from gaitgen.sim.engine import Engine
    from gaitgen.sim.task import Task

    spec = NetworkSpec(JOINTS, (Connection(*JOINTS),))
    signs = np.array([[1.0], [-1.0]])  # in phase, anti-phase
    a, b = spec.weights_for(np.zeros((2, 1)), args.coupling * signs)
    joint_ids = robot.joint_ids(JOINTS)
    try:
        osc = LimitCycle(
            args.tau,
            np.full((2, 2), args.amplitude**2),
            robot.stand_ctrl[joint_ids],
            a=a,
            b=b,
            alpha=args.alpha,
            phase=START_PHASES,
        )
    except ValueError as error:
        raise UsageError(str(error)) from None
    config = EpisodeConfig(episode_s=args.seconds)
    commands = open_loop_commands(robot, joint_ids, osc, config)
    with Engine(robot, workers=2) as engine:
        traj = engine.simulate(commands, config, Task.of(robot), keep_qpos=True)
    sub = robot.control_substeps
    # the angle reached at the end of each control tick, beside the command held during it
    angle = traj.qpos[:, sub - 1 :: sub][:, :, robot.qpos_index[joint_ids]]
    settle = config.settle_ticks(robot)
    time = (np.arange(commands.shape[1]) - settle) * robot.biped.physics.control_period
    return ArmRun(time[settle:], commands[:, settle:, joint_ids], angle[:, settle:], traj.fall_step >= 0)


def _write_csv(path: Path, result: ArmRun) -> None:
    columns = ["t_s"] + [f"{case}_{joint}_{kind}" for case in CASES for joint in JOINTS for kind in ("cpg", "angle")]
    series = [
        source[c, :, j] for c in range(len(CASES)) for j in range(len(JOINTS)) for source in (result.command, result.angle)
    ]
    np.savetxt(path, np.column_stack([result.time, *series]), delimiter=",", header=",".join(columns), comments="",
               fmt="%.6g")


def _plot(path: Path, result: ArmRun, lags: list[float], args: argparse.Namespace) -> None:
    from gaitgen.plotting import pyplot, save_png

    plt = pyplot()

    fig, axes = plt.subplots(len(CASES), 1, figsize=(11, 6.5), sharex=True)
    colours = ("tab:blue", "tab:red")
    for row, (ax, case, lag) in enumerate(zip(axes, CASES, lags)):
        for j, (joint, colour) in enumerate(zip(JOINTS, colours)):
            ax.plot(result.time, result.angle[row, :, j], color=colour, lw=1.4, label=f"{joint} (simulated)")
            ax.plot(result.time, result.command[row, :, j], color=colour, lw=0.8, ls="--", label=f"{joint} (CPG)")
        sign = "+" if row == 0 else "-"
        ax.set_title(f"{case.replace('_', '-')}: b = {sign}{args.coupling:g}, measured |phase_R - phase_L| = {lag:.3f} rad",
                     fontsize=10)
        ax.axvspan(result.time[int(result.time.size * (1 - MEASURED_FRACTION))], result.time[-1], color="0.92", zorder=0)
        ax.set_ylabel("shoulder pitch (rad)")
        ax.grid(alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=8)
    axes[-1].set_xlabel("t (s) after the settle; shaded: where the phase is measured")
    fig.suptitle(f"arm synchronisation on the Nao: tau = {args.tau} s, amplitude = {args.amplitude} rad, "
                 f"starts {START_PHASES[1] - START_PHASES[0]:g} rad apart")
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    save_png(fig, path, dpi=120)


EXPERIMENT = Experiment(
    name="arm-sync",
    help="the Nao's shoulders driven by two coupled oscillators, in phase and anti-phase (thesis Fig. 3.2)",
    run=run,
    add_arguments=add_arguments,
)
