"""Commands that run a result: replay, race, export."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from gaitgen.cli.support import command, emit, result_of, robot_of
from gaitgen.errors import UsageError
from gaitgen.options import positive, within

MAX_TRIALS = 1000  # perturbed starts of one replay


def output(flag: str, suffix: str):
    """An argparse type: a file to write, checked when the arguments are parsed (its extension,
    its directory), so a bad one stops the command before anything runs or is written."""

    def parse(text: str) -> Path:
        from gaitgen.storage import writable

        if Path(text).suffix.lower() != suffix:
            raise UsageError(f"{flag} must end in {suffix}, got {text}")
        return writable(Path(text))

    return parse


def velocity(text: str) -> tuple[float, float, float]:
    """An argparse type: VX,VY,YAW, three finite numbers (the engine's box is checked once the result is read)."""
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"must be VX,VY,YAW (three numbers: m/s, m/s, rad/s), got {text!r}")
    return values  # type: ignore[return-value]


def cmd_replay(args: argparse.Namespace) -> None:
    from gaitgen.playback.replay import replay, replay_commands, tick_table, torso_pitch_deg, video_frames, write_csv

    result = result_of(args, Path(args.result), policy=True)
    video, table, command = args.video, args.csv, args.command
    result.episode(1.0, command)  # a command for a gait that takes none, or outside the box: one line first
    if table is not None and result.kind == "policy":
        raise UsageError(f"replay --csv tabulates a gait's commands; {result.name} is a trained policy")
    if table is not None:  # one replay gives the metrics, the table and the video
        metrics, traj, commands = replay_commands(result, args.seconds, command)
    else:
        metrics, traj = replay(result, args.seconds, keep_qpos=video is not None, command=command)
    summary = {"name": result.name, "gait": result.gait.name, "seconds": args.seconds, **metrics.row(0),
               "steps_simulated": traj.steps_simulated, "torso_pitch_deg": torso_pitch_deg(traj)}
    if command is not None:
        summary["command"] = list(command)
    if args.trials:
        from gaitgen.playback.replay import replay_trials

        summary.update(replay_trials(result, args.seconds, args.trials, args.trial_seed, args.workers, command))
    if table is not None:
        columns, data = tick_table(result, traj, commands)
        write_csv(table, columns, data)
        summary["csv"] = str(table)
        summary["csv_rows"] = len(data)
    if video is not None:
        from gaitgen.sim.render import VIDEO_FPS, frames, save_video

        qpos = video_frames(traj)
        count = save_video(frames(result.robot, qpos), video, VIDEO_FPS, total=len(qpos))
        summary["video"] = str(video)
        summary["video_frames"] = count

    def human(s: dict[str, Any]) -> None:
        fall = f"fell at {s['fall_time_s']:.2f} s" if s["fell"] else "did not fall"
        print(f"{s['gait']} over {s['seconds']:g} s: {s['speed_mps']:.3f} m/s, {s['distance_m']:.2f} m along the "
              f"target, drift {s['drift_m']:.3f} m, heading change {s['heading_change_rad']:+.2f} rad ({s['yaw_rate_rps']:+.3f} rad/s), {fall}")
        print(f"fitness {s['fitness']:.3f}, cost of transport {s['cost_of_transport']:.2f}")
        if s["torso_pitch_deg"] is not None:
            low, median, high = s["torso_pitch_deg"]
            print(f"torso pitch median {median:+.1f} deg (5-95 %: {low:+.1f} to {high:+.1f}; > 0 leans forward)")
        if "survived" in s:
            first = f", first fall at {s['first_fall_s']:.2f} s" if s["first_fall_s"] is not None else ""
            print(f"perturbed starts (joint angles + N(0, {s['sigma_rad']:g} rad), seed {s['trial_seed']}): survived "
                  f"{s['survived']} of {s['trials']}{first}; speed median {s['speed_median_mps']:.3f}, "
                  f"minimum {s['speed_min_mps']:.3f} m/s; yaw rate median {s['yaw_rate_median_rps']:+.3f} rad/s")
        if "csv" in s:
            print(f"wrote {s['csv']} ({s['csv_rows']} rows, one a 10 ms tick)")
        if "video" in s:
            print(f"wrote {s['video']} ({s['video_frames']} frames)")

    emit(summary, args.json, human)


def _add_replay(sub: argparse._SubParsersAction) -> None:
    parser = command(sub, "replay", "run a result file's gait and report (optionally a video)", cmd_replay)
    parser.add_argument("result", metavar="RESULT.json")
    parser.add_argument("--seconds", type=positive(float, "--seconds"), default=30.0, help="episode (default 30)")
    parser.add_argument("--command", type=velocity, default=None, metavar="VX,VY,YAW",
                        help="a walk engine: walk this one command (m/s, m/s, rad/s) throughout instead of its "
                             "validation schedule")
    parser.add_argument("--video", metavar="PATH.mp4", type=output("--video", ".mp4"),
                        help="write a video following the robot")
    parser.add_argument("--trials", type=within(int, "--trials", 1, MAX_TRIALS), default=0, metavar="N",
                        help="also run N perturbed starts (joint angles + N(0, 1e-4 rad), the last with the solver's "
                             "warm start kept): survived N of N, speed median and minimum")
    parser.add_argument("--trial-seed", type=within(int, "--trial-seed", 0, 2**31 - 1), default=0, metavar="S",
                        help="seed of the perturbed starts (default 0)")
    parser.add_argument("--workers", type=within(int, "--workers", 1), default=2,
                        help="threads for the trials (default 2; the numbers do not depend on it)")
    parser.add_argument("--csv", metavar="PATH.csv", type=output("--csv", ".csv"),
                        help="write one row a control tick (10 ms) up to the fall or the end: t_s (from the end of "
                             "the settle, so negative during it), torso x_m, y_m, z_m, yaw_rad, roll_rad and pitch_rad (as "
                             "the IMU's AngleX and AngleY: pitch > 0 leans forward), then each gait "
                             "joint's JOINT_command_rad and JOINT_angle_rad (the angle at the tick's end)")


def cmd_race(args: argparse.Namespace) -> None:
    from gaitgen.playback.race import load_lane, race, unique_names
    from gaitgen.playback.race_media import save_plot, video_frames
    from gaitgen.robots.scene import LANE_SPACING
    from gaitgen.sim.render import VIDEO_FPS, save_video

    video, plot = args.video, args.plot
    robot = robot_of(args)
    lanes = unique_names([load_lane(robot, Path(p), args.seconds) for p in args.lanes])
    result = race(robot, lanes, args.seconds, keep_frames=video is not None)
    summary: dict[str, Any] = {"lanes": result.rows(), "seconds": args.seconds}
    if plot is not None:
        save_plot(result, plot)
        summary["plot"] = str(plot)
    if video is not None:
        summary["video_frames"] = save_video(video_frames(result), video, VIDEO_FPS, total=len(result.frames))
        summary["video"] = str(video)

    def human(s: dict[str, Any]) -> None:
        width = max(4, *(len(row["name"]) for row in s["lanes"]))
        count = len(s["lanes"])
        print(f"race over {s['seconds']:g} s, {count} lane{'s' if count != 1 else ''} {LANE_SPACING:g} m apart")
        print(f"{'lane':<{width}}  {'speed (m/s)':>11}  {'distance (m)':>12}  {'drift (m)':>9}  fall")
        ranked = sorted(s["lanes"], key=lambda row: -row["distance_m"])
        for row in ranked:
            fall = f"fell at {row['fall_time_s']:.2f} s" if row["fell"] else "no fall"
            if row["failure"]:
                fall = row["failure"]
            print(f"{row['name']:<{width}}  {row['speed_mps']:>11.3f}  {row['distance_m']:>12.3f}  {row['drift_m']:>9.3f}  {fall}")
        for key in ("plot", "video"):
            if key in s:
                print(f"wrote {s[key]}")

    emit(summary, args.json, human)


def _add_race(sub: argparse._SubParsersAction) -> None:
    parser = command(sub, "race", "several robots side by side in one scene, each with its own controller", cmd_race)
    parser.add_argument("lanes", nargs="+", metavar="LANE",
                        help="result files (.json), keyframe motions (.motion) or a shipped motion by name "
                             "(keyframe-walk)")
    parser.add_argument("--seconds", type=positive(float, "--seconds"), default=30.0, help="episode (default 30)")
    parser.add_argument("--video", metavar="PATH.mp4", type=output("--video", ".mp4"),
                        help="write a video of all lanes (names, clock and distances drawn on it)")
    parser.add_argument("--plot", metavar="PATH.png", type=output("--plot", ".png"),
                        help="write forward position against time")


def cmd_export(args: argparse.Namespace) -> None:
    from gaitgen.playback.export import checked_export
    from gaitgen.storage import atomic_write, writable

    path = writable(Path(args.motion))
    if path.suffix != ".motion":
        raise UsageError(f"--motion must end in .motion (Webots reads that), got {args.motion}")
    result = result_of(args, Path(args.result))
    export = checked_export(result.robot, result, args.seconds, args.step_ms / 1000)  # refused if it falls
    atomic_write(path, export.text.encode())  # the text the check played
    check = export.check.row(0)
    summary: dict[str, Any] = {
        "motion": str(path), "gait": result.gait.name, "joints": len(export.motion.joints),
        "poses": len(export.motion.times), "duration_s": export.motion.duration, "seconds": export.seconds,
        "settle_s": result.settle_s, "tau_factors": list(export.tau_factors),
        "checked": {"fell": check["fell"], "distance_m": check["distance_m"], "speed_mps": check["speed_mps"]},
    }

    def human(s: dict[str, Any]) -> None:
        sprint = f", tau x {' -> '.join(f'{f:g}' for f in s['tau_factors'])}" if s["tau_factors"] else ""
        print(f"wrote {s['motion']}: {s['gait']} from the stand pose, {s['settle_s']:g} s settle + {s['seconds']:g} s "
              f"of walk{sprint}, {s['poses']} poses of {s['joints']} joints over {s['duration_s']:.3f} s (play it once)")
        print(f"checked: played in simulation it did not fall, {s['checked']['distance_m']:.2f} m "
              f"({s['checked']['speed_mps']:.3f} m/s)")

    emit(summary, args.json, human)


def _add_export(sub: argparse._SubParsersAction) -> None:
    from gaitgen.options import number

    parser = command(sub, "export", "write a result's gait as a Webots .motion keyframe file (checked in simulation "
                     "first: one that falls is refused)", cmd_export)
    parser.add_argument("result", metavar="RESULT.json")
    parser.add_argument("--motion", required=True, metavar="PATH.motion", help="the .motion file to write")
    parser.add_argument("--seconds", type=positive(float, "--seconds"), default=30.0,
                        help="walk after the settle, from the stand pose; the check plays it all (default 30)")
    parser.add_argument("--step-ms", type=number(float, "--step-ms", 0, 1000.0, above=True), default=10.0,
                        help="keyframe spacing in ms (default 10, one control tick: the gait's own commands)")


def add_commands(sub: argparse._SubParsersAction) -> None:
    for add in (_add_replay, _add_race, _add_export):
        add(sub)
