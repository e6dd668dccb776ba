"""Thesis Fig. 2.7: one limit-cycle oscillator converging onto its cycle from several initial states.

The starts run as one population (same parameters, different states). Amplitude and period are
measured on the simulated signal after convergence (the last 40% of the run): half the
peak-to-peak swing and the mean time between upward crossings.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from gaitgen.cpg import LimitCycle, amplitude, mean_period
from gaitgen.errors import UsageError
from gaitgen.experiments.base import Experiment
from gaitgen.options import number, positive

# Initial (x, v) in units of sqrt(E): three inside the cycle, three outside.
STARTS = np.array([(0.05, 0.0), (0.0, 0.4), (-0.5, -0.3), (1.8, 0.0), (-1.2, 1.5), (0.3, -2.2)])
MEASURED_FRACTION = 0.4


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--tau", type=positive(float, "--tau", 10.0), default=0.2, help="time constant tau, s (period 2 pi tau; default 0.2)")
    parser.add_argument("--energy", type=positive(float, "--energy", 10.0), default=0.25, help="energy E, rad^2 (amplitude sqrt(E); default 0.25)")
    parser.add_argument("--alpha", type=positive(float, "--alpha", 100.0), default=1.0, help="convergence rate alpha (default 1)")
    parser.add_argument("--seconds", type=positive(float, "--seconds", 600.0), default=10.0, help="simulated time, s (default 10)")
    parser.add_argument("--dt", type=number(float, "--dt", 0.001, 0.1), default=0.01, help="integration step, s (default 0.01, the control period)")


def run(args: argparse.Namespace, out_dir: Path) -> dict[str, Any]:
    if not args.seconds * MEASURED_FRACTION >= 3 * 2 * np.pi * args.tau:
        raise UsageError(f"--seconds {args.seconds} is too short: the measured last 40% must hold 3 periods")
    n_steps = int(round(args.seconds / args.dt))
    try:
        osc = LimitCycle(args.tau, np.full((len(STARTS), 1), args.energy), alpha=args.alpha)
    except ValueError as error:
        raise UsageError(str(error)) from None
    osc.set_state(STARTS[:, :1] * np.sqrt(args.energy), STARTS[:, 1:] * np.sqrt(args.energy))
    x, v = _simulate(osc, n_steps, args.dt)
    settled = slice(int(n_steps * (1 - MEASURED_FRACTION)), None)
    amplitudes = np.array([amplitude(x[settled, k]) for k in range(len(STARTS))])
    periods = np.array([mean_period(x[settled, k], args.dt) for k in range(len(STARTS))])
    sqrt_e, two_pi_tau = float(np.sqrt(args.energy)), float(2 * np.pi * args.tau)

    time = np.arange(n_steps) * args.dt
    _write_csv(out_dir / "oscillator.csv", time, x, v)
    _plot(out_dir / "oscillator.png", time, x, v, sqrt_e, args)
    return {
        "amplitude": float(amplitudes.mean()),
        "period_s": float(periods.mean()),
        "sqrt_E": sqrt_e,
        "two_pi_tau": two_pi_tau,
        "amplitude_max_rel_error": float(np.abs(amplitudes / sqrt_e - 1).max()),
        "period_max_rel_error": float(np.abs(periods / two_pi_tau - 1).max()),
        "initial_states": len(STARTS),
    }


def _simulate(osc: LimitCycle, n_steps: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """x and v at every step, each (n_steps, starts)."""
    x = np.empty((n_steps, osc.shape[0]))
    v = np.empty_like(x)
    for k in range(n_steps):
        state_x, state_v = osc.state()
        x[k], v[k] = state_x[:, 0], state_v[:, 0]
        osc.step(dt)
    return x, v


def _write_csv(path: Path, time: np.ndarray, x: np.ndarray, v: np.ndarray) -> None:
    columns = ["t_s"] + [f"{name}_start{k}" for k in range(x.shape[1]) for name in ("x", "v")]
    data = np.column_stack([time] + [series[:, k] for k in range(x.shape[1]) for series in (x, v)])
    np.savetxt(path, data, delimiter=",", header=",".join(columns), comments="", fmt="%.6g")


def _plot(path: Path, time: np.ndarray, x: np.ndarray, v: np.ndarray, sqrt_e: float, args: argparse.Namespace) -> None:
    from gaitgen.plotting import pyplot, save_png

    plt = pyplot()

    fig, (portrait, series) = plt.subplots(1, 2, figsize=(12, 5), gridspec_kw={"width_ratios": [1, 1.6]})
    angle = np.linspace(0, 2 * np.pi, 200)
    portrait.plot(sqrt_e * np.sin(angle), sqrt_e * np.cos(angle), "k--", lw=1.5, zorder=3, label="x² + v² = E")
    for k in range(x.shape[1]):
        (line,) = portrait.plot(x[:, k], v[:, k], lw=0.9)
        portrait.plot(x[0, k], v[0, k], "o", color=line.get_color())
        series.plot(time, x[:, k], lw=0.9, color=line.get_color())
    portrait.set(xlabel="x (rad)", ylabel="v = tau dx/dt (rad)", title="phase portrait", aspect="equal")
    portrait.legend(loc="upper right")
    for level in (sqrt_e, -sqrt_e):
        series.axhline(level, color="k", ls="--", lw=1)
    shown_periods = 4
    series.set_xlim(0, min(time[-1], shown_periods * 2 * np.pi * args.tau))
    series.set(xlabel="t (s)", ylabel="x (rad)", title=f"first {shown_periods} periods (dashed: ±sqrt(E))")
    fig.suptitle(f"limit-cycle oscillator: tau = {args.tau} s, E = {args.energy} rad², alpha = {args.alpha}")
    fig.tight_layout()
    save_png(fig, path, dpi=120)


EXPERIMENT = Experiment(
    name="oscillator",
    help="one limit-cycle oscillator converging onto its cycle from several starts (thesis Fig. 2.7)",
    run=run,
    add_arguments=add_arguments,
)
