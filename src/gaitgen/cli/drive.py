"""`gaitgen drive SCHEDULE`: one robot, one CPG, walking a schedule of commands."""

from __future__ import annotations

import argparse
from typing import Any

from gaitgen.cli.playback import output
from gaitgen.cli.support import command, emit
from gaitgen.options import inward, positive

SCHEDULE_HELP = (
    "when to do what: 'TIME:COMMAND[@SPEED] ...' in seconds from the start, e.g. "
    "'0:forward@0.2 8:left 14:turn-left 20:stop 25:forward', the first at 0, times increasing; or a "
    "TOML file of [[segment]] tables (at = 0.0, command = \"forward\", speed = 0.2). Commands: forward, "
    "left, right, turn-left, turn-right (each a shipped result: frontal, lateral-left, lateral-right, "
    "turn-left, turn-right; those not shipped are refused) and stop (the stand pose). Each takes @SPEED: "
    "m/s along its direction (rad/s for a turn), within the range its measured speed map covers")


def _schedule(text: str):
    from gaitgen.drive.schedule import read_schedule

    return read_schedule(text)


def cmd_drive(args: argparse.Namespace) -> None:
    from gaitgen.drive.run import drive, segment_rows, shipped_speed_maps
    from gaitgen.drive.schedule import check_length, default_seconds
    from gaitgen.robots import DEFAULT_ROBOT, load

    segments = args.schedule
    seconds = args.seconds if args.seconds is not None else default_seconds(segments)
    check_length(segments, seconds)
    robot = load(DEFAULT_ROBOT)
    wanted = list(dict.fromkeys(s.command for s in segments if s.speed is not None))
    speeds = shipped_speed_maps(robot, wanted)
    run = drive(robot, segments, seconds, speeds, keep_qpos=args.video is not None)
    summary: dict[str, Any] = {"seconds": seconds, "fell": run.fall_time_s is not None,
                               "fall_time_s": run.fall_time_s, "segments": segment_rows(run),
                               "speed_ranges": {name: list(m.range) for name, m in speeds.items()},
                               "speed_knobs": {name: m.knob for name, m in speeds.items()},
                               "speed_units": {name: m.unit for name, m in speeds.items()}}
    if args.plot is not None:
        from gaitgen.drive.media import save_plot

        save_plot(run, args.plot)
        summary["plot"] = str(args.plot)
    if args.video is not None:
        from gaitgen.drive.media import video_frames
        from gaitgen.sim.render import VIDEO_FPS, save_video

        summary["video_frames"] = save_video(video_frames(robot, run), args.video, VIDEO_FPS)
        summary["video"] = str(args.video)
    emit(summary, args.json, _human)


def _human(s: dict[str, Any]) -> None:
    fall = f"fell at {s['fall_time_s']:.2f} s" if s["fell"] else "did not fall"
    print(f"drive over {s['seconds']:g} s: {fall}; velocities in the robot's frame over each segment's last 2 s")
    print(f"{'t0 (s)':>6}  {'t1 (s)':>6}  {'command':<16}  {'vx (m/s)':>8}  {'vy (m/s)':>8}  {'yaw (rad/s)':>11}  "
          f"{'drift (m)':>9}")
    for row in s["segments"]:
        name = row["command"] if row["speed"] is None else f"{row['command']}@{row['speed']:g}"
        cells = [_cell(row[k], w) for k, w in (("vx", 8), ("vy", 8), ("yaw_rate", 11))]
        drift = _cell(row["drift_m"], 9) if "drift_m" in row else " " * 9
        print(f"{row['t0']:>6.1f}  {row['t1']:>6.1f}  {name:<16}  {'  '.join(cells)}  {drift}".rstrip())
    for name, (low, high) in s["speed_ranges"].items():
        low, high = inward(low, high)  # printed bounds that @SPEED takes
        print(f"{name}: shipped speed range {low} to {high} {s['speed_units'][name]} (its {s['speed_knobs'][name]} scaled)")
    for key in ("plot", "video"):
        if key in s:
            print(f"wrote {s[key]}")


def _cell(value: float | None, width: int) -> str:
    return f"{'—':>{width}}" if value is None else f"{value:>+{width}.3f}"


def add_commands(sub: argparse._SubParsersAction) -> None:
    parser = command(sub, "drive", "one robot, one CPG that never restarts, walking a schedule of commands "
                                   "(forward, left, right, turns, stop), each switch a continuous morph: 1 s, a stop 2.5 s, "
                                   "a change of gait 3 s (a stop, then the new gait fades in)", cmd_drive)
    parser.add_argument("schedule", metavar="SCHEDULE", type=_schedule, help=SCHEDULE_HELP)
    parser.add_argument("--seconds", type=positive(float, "--seconds"), default=None,
                        help="length of the run (default: the last segment's start + 6 s); every segment must "
                             "start before it")
    parser.add_argument("--video", metavar="PATH.mp4", type=output("--video", ".mp4"),
                        help="write a video following the robot, the clock and the current command on it")
    parser.add_argument("--plot", metavar="PATH.png", type=output("--plot", ".png"),
                        help="write commanded against measured vx, vy and yaw rate over time")
