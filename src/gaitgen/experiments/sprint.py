"""Thesis Fig. 3.11: the walk speeds up while it runs, by lowering the CPG's tau step by step.

The schedule holds tau x --start (of each gait's own tau) for --hold seconds, then multiplies it
by --factor at each of --steps changes (the --contrast lane from --contrast-start). It is an `EpisodeConfig` with those `tau_factors`, run by
the same code as evolution, validation, replay and deploy (`control.shaping.scheduled`:
`set_params(tau=...)` on the running oscillator, no restart; `Evaluator`: open or closed loop).
Two robots walk it, each on its own tau:

- RESULT (default: the shipped `frontal-sprint`), a gait evolved with a [sprint] table, i.e.
  every episode of its evolution stepped tau from 1.5 x to 1 x its gene (several RESULTs: a lane
  each, e.g. the runs of several seeds, and the median and minimum of their first and last
  segment's speed);
- --contrast (default: the shipped `frontal`, the plain walk, evolved at one frequency), by default
  from its own tau (--contrast-start 1, the experiment as it was before the sprint gait) to show
  how an evolved walk does faster than it was evolved for; --contrast-start 1.5 shows it slower.

A segment's speed is the torso's displacement along the gait's target over the segment's last
HELD_S seconds, counted only if the robot is still standing at the segment's end. At each change
the largest per-tick step of the CPG's own output (open loop) over the change is compared with
the largest of the second before it (continuous: of the same size).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from gaitgen.errors import UsageError
from gaitgen.experiments.base import Experiment
from gaitgen.options import number, positive, within

if TYPE_CHECKING:
    from gaitgen.control.timeline import EpisodeConfig
    from gaitgen.results import Result

HELD_S = 5.0
SPEED_WINDOW_S = 1.0
DEFAULT_RESULT, DEFAULT_CONTRAST = "frontal-sprint", "frontal"


@dataclass(frozen=True)
class SprintLane:
    """One robot of the sprint: its result, CPG output (ticks, oscillators) and torso position per tick."""

    name: str
    result: Result
    factors: tuple[float, ...]  # the schedule's tau factor of each segment
    targets: np.ndarray
    position: np.ndarray  # displacement along the target at each tick's end, NaN after a fall
    fall_tick: int | None

    @property
    def taus(self) -> np.ndarray:
        """Tau of each segment."""
        return self.result.tau * np.asarray(self.factors)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("result", nargs="*", default=[DEFAULT_RESULT],
                        help=f"best.json files (or shipped results' names) to speed up, a lane each (default "
                             f"{DEFAULT_RESULT})")
    parser.add_argument("--contrast", default=DEFAULT_CONTRAST,
                        help=f"a second result on the same schedule, beside it (default {DEFAULT_CONTRAST}, the plain "
                             "walk; 'none': no second lane)")
    parser.add_argument("--steps", type=positive(int, "--steps", 20), default=4, help="number of tau changes (default 4)")
    parser.add_argument("--factor", type=number(float, "--factor", 0, 1, above=True, below=True), default=0.9,
                        help="tau multiplier at each change, < 1 (default 0.9)")
    parser.add_argument("--start", type=number(float, "--start", 0, 4, above=True), default=1.5,
                        help="tau multiplier of the first segment (default 1.5: 1 / 1.5 of the gait's own frequency)")
    parser.add_argument("--contrast-start", type=number(float, "--contrast-start", 0, 4, above=True), default=1.0,
                        help="tau multiplier of the contrast's first segment (default 1: its own tau)")
    parser.add_argument("--hold", type=within(float, "--hold", HELD_S, 60.0), default=7.0,
                        help=f"seconds per tau, >= {HELD_S:g} (default 7)")


def run(args: argparse.Namespace, out_dir: Path) -> dict[str, Any]:
    from gaitgen.control.timeline import EpisodeConfig
    from gaitgen.results import read_result

    results = [read_result(path) for path in args.result]
    robot = results[0].robot
    dt = robot.biped.physics.control_period
    starts = [args.start] * len(results)
    if args.contrast != "none":
        results.append(read_result(args.contrast, robot.key))
        starts.append(args.contrast_start)
    settle_s = results[0].settle_s
    for result in results:
        if result.settle_s != settle_s:
            raise UsageError(f"{result.path}: settle {result.settle_s:g} s, not the {settle_s:g} s of {results[0].path}; "
                             "the lanes must change tau at the same ticks")
    hold = int(round(args.hold / dt))
    configs = [EpisodeConfig(episode_s=hold * (args.steps + 1) * dt, settle_s=settle_s,
                             tau_factors=tuple(float(start * args.factor**k) for k in range(args.steps + 1)))
               for start in starts]
    names = [r.name if [x.name for x in results].count(r.name) == 1 else f"{r.name}-{k}" for k, r in enumerate(results)]
    lanes = [_walk(robot, name, result, config) for name, result, config in zip(names, results, configs)]
    config, factors = configs[0], configs[0].tau_factors

    settle = config.settle_ticks(robot)
    time = (np.arange(config.ticks(robot)) - settle) * dt
    changes = settle + hold * np.arange(1, len(factors))
    reports = {lane.name: _report(lane, lane_config, changes, time, robot) for lane, lane_config in zip(lanes, configs)}
    speeds = [_speed(lane.position, dt) for lane in lanes]
    _write_csv(out_dir, time, config.segment_ticks(robot), lanes, speeds, reports)
    _plot(out_dir / "sprint.png", time, config.segment_ticks(robot), lanes, reports, speeds, args)
    own = reports[lanes[0].name]
    first, last = own["speed_mps"][0], own["speed_mps"][-1]
    summary = {
        "gait": lanes[0].result.gait.name,
        "tau_factors": list(factors),
        "frequency_span": max(factors) / min(factors),
        "frequency_hz": own["frequency_hz"],
        "speed_mps": own["speed_mps"],
        "first_speed_mps": first,
        "last_speed_mps": last,
        "speedup": last / first if first and last is not None and first > 0 else None,
        "fell": own["fell"],
        "held_s": HELD_S,
    }
    if len(args.result) > 1:
        summary["results"] = _over_results([reports[lane.name] for lane in lanes[: len(args.result)]])
    return {**summary, "lanes": reports}


def _over_results(reports: list[dict[str, Any]]) -> dict[str, Any]:
    """Median and minimum over the RESULT lanes of the speed at the lowest and at the highest frequency
    (a lane that fell before a segment's end counts 0 there)."""
    first = [r["speed_mps"][0] or 0.0 for r in reports]
    last = [r["speed_mps"][-1] or 0.0 for r in reports]
    return {
        "count": len(reports),
        "first_speed_median_mps": float(np.median(first)), "first_speed_min_mps": min(first),
        "last_speed_median_mps": float(np.median(last)), "last_speed_min_mps": min(last),
        "fell": sum(r["fell"] for r in reports),
        "last_above_first": sum(b > a for a, b in zip(first, last)),
        "speed_rises": sum(r["speed_rises"] for r in reports),
    }


def _walk(robot, name: str, result: Result, config: EpisodeConfig) -> SprintLane:
    """The result's gait on the schedule, through the evaluation engine (as a replay runs it)."""
    from gaitgen.control.shaping import cpg_targets
    from gaitgen.sim.evaluate import Evaluator

    evaluator = Evaluator(robot, result.gait, result.oscillator, config, workers=1)
    try:
        traj = evaluator.trajectories(result.genes[None])
    finally:
        evaluator.close()
    sub = robot.control_substeps
    position = (traj.torso[0, sub - 1 :: sub, :2] - traj.start[:2]) @ result.task(robot).target
    fall = int(traj.fall_step[0])
    targets = cpg_targets(result.cpg(), config, robot)[0]
    return SprintLane(name, result, config.tau_factors, targets, position, fall // sub if fall >= 0 else None)


def _report(lane: SprintLane, config: EpisodeConfig, changes: np.ndarray, time: np.ndarray, robot) -> dict[str, Any]:
    dt = robot.biped.physics.control_period
    held = int(round(HELD_S / dt))
    ends = [*changes.tolist(), time.size]
    standing = [lane.fall_tick is None or lane.fall_tick >= end for end in ends]
    speeds = [float(lane.position[end - 1] - lane.position[end - 1 - held]) / HELD_S if up else None
              for end, up in zip(ends, standing)]
    step = np.abs(np.diff(lane.targets, axis=0)).max(axis=1)  # step[t]: the change from tick t to t + 1
    second = int(round(1.0 / dt))
    jumps = [float(step[c - 1 : c + 1].max() / step[c - 1 - second : c - 1].max()) for c in changes]
    counted = [s for s in speeds if s is not None]
    return {
        "result": str(lane.result.path),
        "own_tau": lane.result.tau,
        "tau_factor": list(config.tau_factors),
        "frequency_hz": [float(1 / (2 * np.pi * tau)) for tau in lane.taus],
        "speed_mps": speeds,
        "speed_rises": all(standing) and all(b > a for a, b in zip(counted, counted[1:])),
        "fell": lane.fall_tick is not None,
        "fall_time_s": None if lane.fall_tick is None else float(time[lane.fall_tick]),
        "fall_segment": None if lane.fall_tick is None else int(config.segment_ticks(robot)[lane.fall_tick]),
        "jump_ratio": jumps,
        "max_jump_ratio": max(jumps),
    }


def _speed(position: np.ndarray, dt: float) -> np.ndarray:
    """Centred moving speed over SPEED_WINDOW_S (NaN near the ends and after a fall)."""
    half = int(round(SPEED_WINDOW_S / dt / 2))
    speed = np.full(position.size, np.nan)
    speed[half:-half] = (position[2 * half :] - position[: -2 * half]) / (2 * half * dt)
    return speed


def _key(lane: SprintLane) -> str:
    return lane.name.replace("-", "_")


def _write_csv(out_dir: Path, time: np.ndarray, segment: np.ndarray, lanes: list[SprintLane], speeds: list[np.ndarray],
               reports: dict[str, dict[str, Any]]) -> None:
    """sprint.csv: per tick, each lane's frequency, speed and first joint's CPG output; segments.csv: per segment."""
    columns, series = ["t_s"], [time]
    for lane, speed in zip(lanes, speeds):
        columns += [f"{_key(lane)}_frequency_hz", f"{_key(lane)}_speed_mps", f"{_key(lane)}_{lane.result.gait.joints[0]}_cpg_rad"]
        series += [1 / (2 * np.pi * lane.taus[segment]), speed, lane.targets[:, 0]]
    np.savetxt(out_dir / "sprint.csv", np.column_stack(series), delimiter=",", header=",".join(columns), comments="",
               fmt="%.6g")
    rows = ["lane,segment,tau_factor,tau,frequency_hz,speed_mps"]
    for lane in lanes:
        report = reports[lane.name]
        for k, (factor, tau, frequency, speed) in enumerate(zip(report["tau_factor"], lane.taus, report["frequency_hz"],
                                                                report["speed_mps"])):
            rows.append(f"{lane.name},{k},{factor:.6g},{tau:.6g},{frequency:.6g},{'' if speed is None else f'{speed:.6g}'}")
    (out_dir / "segments.csv").write_text("\n".join(rows) + "\n")


def _plot(path: Path, time: np.ndarray, segment: np.ndarray, lanes: list[SprintLane], reports: dict[str, dict[str, Any]],
          speeds: list[np.ndarray], args: argparse.Namespace) -> None:
    from gaitgen.plotting import pyplot, save_png

    plt = pyplot()
    fig = plt.figure(figsize=(12, 8))
    grid = fig.add_gridspec(2, 2, height_ratios=[1.3, 1])
    speed_ax = fig.add_subplot(grid[0, :])
    frequency_ax = speed_ax.twinx()
    colors = {}
    for lane, speed in zip(lanes, speeds):
        report = reports[lane.name]
        (line,) = speed_ax.plot(time, speed, lw=1.3, label=f"{lane.name}: speed")
        colors[lane.name] = line.get_color()
        frequency_ax.step(time, 1 / (2 * np.pi * lane.taus[segment]), where="post", color=line.get_color(), lw=1.0,
                          ls=":", label=f"{lane.name}: frequency")
        if report["fell"]:
            speed_ax.axvline(report["fall_time_s"], color=line.get_color(), lw=0.8, ls="--")
    speed_ax.set(xlabel="t (s)", ylabel=f"speed along the target (m/s, {SPEED_WINDOW_S:g} s window)",
                 title=f"{', '.join(lane.name for lane in lanes[: len(args.result)])}: tau x {args.start:g}, then "
                       f"x {args.factor:g} every {args.hold:g} s"
                       + (f"; {lanes[-1].name} from x {args.contrast_start:g}" if args.contrast != "none" else "")
                       + " (dashed vertical: fall)")
    frequency_ax.set_ylabel("CPG frequency 1 / (2 pi tau) (Hz, dotted)")
    speed_ax.grid(alpha=0.3)
    handles = speed_ax.get_legend_handles_labels()[0] + frequency_ax.get_legend_handles_labels()[0]
    speed_ax.legend(handles, [h.get_label() for h in handles], loc="upper left", fontsize=8, ncol=2)

    held_ax = fig.add_subplot(grid[1, 0])
    for lane in lanes:
        report = reports[lane.name]
        points = [(f, s) for f, s in zip(report["frequency_hz"], report["speed_mps"]) if s is not None]
        label = lane.name + (f" (fell in segment {report['fall_segment'] + 1})" if report["fell"] else "")
        held_ax.plot([f for f, _ in points], [s for _, s in points], "o-", color=colors[lane.name], label=label)
    held_ax.set(xlabel="CPG frequency (Hz)", ylabel=f"speed over a segment's last {HELD_S:g} s (m/s)",
                title="speed against frequency (standing segments)")
    held_ax.grid(alpha=0.3)
    held_ax.legend(fontsize=8)

    jump_ax = fig.add_subplot(grid[1, 1])
    width = 0.8 / len(lanes)
    changes = len(reports[lanes[0].name]["jump_ratio"])
    for k, lane in enumerate(lanes):
        ratios = reports[lane.name]["jump_ratio"]
        jump_ax.bar(np.arange(len(ratios)) + k * width, ratios, width, color=colors[lane.name], label=lane.name)
    jump_ax.axhline(1.0, color="k", lw=0.8)
    jump_ax.set(xlabel="change", ylabel="step at the change / largest of the second before",
                title="CPG output continuity at each change (1: no jump)")
    jump_ax.set_xticks(np.arange(changes) + 0.4 - width / 2, [str(k + 1) for k in range(changes)])
    jump_ax.legend(fontsize=8)
    fig.tight_layout()
    save_png(fig, path, dpi=120)


EXPERIMENT = Experiment(
    name="sprint",
    help="raise the CPG's frequency step by step while the robot walks (thesis Fig. 3.11)",
    run=run,
    add_arguments=add_arguments,
)
