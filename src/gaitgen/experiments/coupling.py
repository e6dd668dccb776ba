"""Thesis Tables 2.2/2.3 (Mojon's experiment): the phase two coupled oscillators lock at, over (a, b).

Each grid cell is one `Connection("x1", "x2", a, b)` with the default reverse weights, i.e.
a_12 = a, a_21 = -a, b_12 = b_21 = b, and all cells run as one population. The locked phase
difference is phase_2 - phase_1 in (-pi, pi] (positive: x2 ahead), measured from upward
crossings over the last quarter of the run; the first-order prediction is atan2(a, b). A cell
whose per-cycle difference still drifts by more than LOCK_TOLERANCE_RAD is "not locked" (NaN),
and so is the uncoupled cell a = b = 0. The JSON reports absolute values, so anti-phase is pi.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from gaitgen.cpg import Connection, LimitCycle, NetworkSpec, phase_differences, trajectory, wrap
from gaitgen.errors import UsageError
from gaitgen.experiments.base import Experiment
from gaitgen.options import positive, within

CASES = {"b_positive_rad": (0.0, 0.5), "b_negative_rad": (0.0, -0.5), "quarter_period_rad": (0.5, 0.0)}
"""Named (a, b) cells reported in the JSON: expected 0, pi and pi/2."""
START_PHASES = (0.0, 2.0)
LOCK_TOLERANCE_RAD = 0.01
MEASURED_FRACTION = 0.25


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--tau", type=positive(float, "--tau", 10.0), default=0.1, help="time constant tau, s (default 0.1)")
    parser.add_argument("--energy", type=positive(float, "--energy", 10.0), default=0.25, help="energy E_1, rad^2 (default 0.25)")
    parser.add_argument("--energy2", type=positive(float, "--energy2", 10.0), help="energy E_2, rad^2 (default: E_1)")
    parser.add_argument("--alpha", type=positive(float, "--alpha", 100.0), default=1.0, help="convergence rate alpha (default 1)")
    parser.add_argument("--seconds", type=positive(float, "--seconds", 600.0), default=60.0, help="simulated time, s (default 60)")
    parser.add_argument("--grid", type=within(int, "--grid", 2, 21), default=9, help="grid points per weight (default 9)")
    parser.add_argument("--max-weight", type=positive(float, "--max-weight", 10.0), default=1.0, help="weights run from -W to W (default 1)")


def run(args: argparse.Namespace, out_dir: Path) -> dict[str, Any]:
    dt = 0.01
    weights = np.linspace(-args.max_weight, args.max_weight, args.grid)
    grid_a, grid_b = (w.ravel() for w in np.meshgrid(weights, weights, indexing="ij"))
    a = np.concatenate([grid_a, [case[0] for case in CASES.values()]])
    b = np.concatenate([grid_b, [case[1] for case in CASES.values()]])
    x = _simulate(a, b, args, dt)

    measured = slice(int(x.shape[1] * (1 - MEASURED_FRACTION)), None)
    lags = np.array([_locked_lag(x[p, measured], dt) for p in range(len(a))])
    lags[(a == 0) & (b == 0)] = np.nan

    cells = slice(0, grid_a.size)
    _write_table(out_dir / "coupling.csv", grid_a, grid_b, lags[cells])
    case_x = x[grid_a.size :]
    _write_cases(out_dir / "coupling_cases.csv", case_x, dt)
    _plot(out_dir / "coupling.png", weights, lags[cells].reshape(args.grid, args.grid), case_x, dt, args)
    summary: dict[str, Any] = {name: float(abs(lag)) for name, lag in zip(CASES, lags[grid_a.size :])}
    summary.update(
        cells=int(grid_a.size),
        locked_cells=int(np.isfinite(lags[cells]).sum()),
        max_first_order_error_rad=float(np.nanmax(np.abs(wrap(lags[cells] - np.arctan2(grid_a, grid_b))))),
    )
    return summary


def _simulate(a: np.ndarray, b: np.ndarray, args: argparse.Namespace, dt: float) -> np.ndarray:
    """x of both oscillators for every (a, b), (population, steps, 2)."""
    spec = NetworkSpec(("x1", "x2"), (Connection("x1", "x2"),))
    weights_a, weights_b = spec.weights_for(a[:, None], b[:, None])
    energy2 = args.energy if args.energy2 is None else args.energy2
    n_steps = int(round(args.seconds / dt))
    try:
        osc = LimitCycle(
            args.tau,
            np.tile([args.energy, energy2], (len(a), 1)),
            a=weights_a,
            b=weights_b,
            alpha=args.alpha,
            phase=START_PHASES,
        )
    except ValueError as error:
        raise UsageError(str(error)) from None
    if not n_steps * dt * MEASURED_FRACTION >= 5 * 2 * np.pi * args.tau:
        raise UsageError(f"--seconds {args.seconds} is too short: the measured last quarter must hold 5 periods")
    return trajectory(osc, n_steps, dt)


def _locked_lag(x: np.ndarray, dt: float) -> float:
    """phase_2 - phase_1, or NaN when the per-cycle values still drift."""
    per_cycle = phase_differences(x[:, 1], x[:, 0], dt)
    if per_cycle.size < 2:
        return float("nan")
    mean = np.angle(np.exp(1j * per_cycle).mean())
    if np.abs(wrap(per_cycle - mean)).max() > LOCK_TOLERANCE_RAD:
        return float("nan")
    return float(mean)


def _write_table(path: Path, a: np.ndarray, b: np.ndarray, lags: np.ndarray) -> None:
    header = "a,b,phase_lag_rad,abs_phase_lag_rad,first_order_rad,locked"
    data = np.column_stack([a, b, lags, np.abs(lags), np.arctan2(a, b), np.isfinite(lags)])
    np.savetxt(path, data, delimiter=",", header=header, comments="", fmt="%.6g")


def _write_cases(path: Path, x: np.ndarray, dt: float) -> None:
    columns = ["t_s"] + [f"{name.removesuffix('_rad')}_x{k}" for name in CASES for k in (1, 2)]
    data = np.column_stack([np.arange(x.shape[1]) * dt] + [x[c, :, k] for c in range(len(CASES)) for k in (0, 1)])
    np.savetxt(path, data, delimiter=",", header=",".join(columns), comments="", fmt="%.6g")


def _plot(
    path: Path, weights: np.ndarray, lags: np.ndarray, case_x: np.ndarray, dt: float, args: argparse.Namespace
) -> None:
    from gaitgen.plotting import pyplot, save_png

    plt = pyplot()

    fig = plt.figure(figsize=(13, 6))
    grid = fig.add_gridspec(len(CASES), 2, width_ratios=[1.2, 1])
    heat = fig.add_subplot(grid[:, 0])
    image = heat.imshow(
        lags, origin="lower", cmap="twilight_shifted", vmin=-np.pi, vmax=np.pi, extent=_extent(weights)
    )
    for (i, j), lag in np.ndenumerate(lags):
        text = "—" if np.isnan(lag) else f"{lag:.2f}"
        color = "white" if abs(lag) > 2.0 else "black"
        heat.text(weights[j], weights[i], text, ha="center", va="center", fontsize=7, color=color)
    heat.set(xlabel="b (b_12 = b_21)", ylabel="a (a_12 = a, a_21 = -a)", title="locked phase_2 - phase_1 (rad)")
    fig.colorbar(image, ax=heat, ticks=[-np.pi, -np.pi / 2, 0, np.pi / 2, np.pi]).ax.set_yticklabels(
        ["-π", "-π/2", "0", "π/2", "π"]
    )
    shown = int(round(3 * 2 * np.pi * args.tau / dt))
    time = np.arange(case_x.shape[1] - shown, case_x.shape[1]) * dt
    for row, (name, (a, b)) in enumerate(CASES.items()):
        ax = fig.add_subplot(grid[row, 1])
        ax.plot(time, case_x[row, -shown:, 0], label="x1")
        ax.plot(time, case_x[row, -shown:, 1], label="x2")
        ax.set_title(f"a = {a}, b = {b}", fontsize=9)
        ax.set_ylabel("x (rad)")
        if row == 0:
            ax.legend(loc="upper right", fontsize=8)
    ax.set_xlabel("t (s), end of the run")
    energy2 = args.energy if args.energy2 is None else args.energy2
    fig.suptitle(f"two coupled oscillators: tau = {args.tau} s, E = {args.energy}/{energy2} rad², alpha = {args.alpha}")
    fig.tight_layout()
    save_png(fig, path, dpi=120)


def _extent(weights: np.ndarray) -> tuple[float, float, float, float]:
    half = (weights[1] - weights[0]) / 2
    return (weights[0] - half, weights[-1] + half, weights[0] - half, weights[-1] + half)


EXPERIMENT = Experiment(
    name="coupling",
    help="two coupled oscillators: the locked phase difference over the weights (a, b) (thesis Tables 2.2, 2.3)",
    run=run,
    add_arguments=add_arguments,
)
