"""`gaitgen drive SCHEDULE`: one robot, one CPG, walking a schedule of commands: gait names through the
Driver, or velocities (and --random, --goto) through the walk engine (`drive.velocity`)."""

from __future__ import annotations

import argparse
from typing import Any

from gaitgen.cli.playback import output
from gaitgen.cli.support import command, emit, robot_of
from gaitgen.errors import UsageError
from gaitgen.options import inward, positive, within

SCHEDULE_HELP = (
    "when to do what: 'TIME:COMMAND[@SPEED] ...' in seconds from the start, e.g. "
    "'0:forward@0.2 8:left 14:turn-left 20:stop 25:forward', the first at 0, times increasing; or a "
    "TOML file of [[segment]] tables (at = 0.0, command = \"forward\", speed = 0.2). Commands: forward, "
    "left, right, turn-left, turn-right (each a shipped result: frontal, lateral-left, lateral-right, "
    "turn-left, turn-right; on another robot its own, t1-frontal for forward on the T1; those not shipped are "
    "refused) and stop (the stand pose). Each takes @SPEED: "
    "m/s along its direction (rad/s for a turn), within the range its measured speed map covers")


def _schedule(text: str):
    from gaitgen.drive.schedule import read_schedule

    return read_schedule(text)


def _any_schedule(text: str):
    """A gait-name schedule (the Driver's), or a velocity one (the walk engine's), checked for syntax here."""
    from gaitgen.drive.velocity import is_velocity_schedule, read_velocities

    return read_velocities(text) if is_velocity_schedule(text) else _schedule(text)


def _pose(text: str) -> tuple[float, float, float]:
    parts = text.split(",")
    try:
        pose = tuple(float(v) for v in parts)
    except ValueError:
        pose = ()
    if len(pose) != 3 or not all(abs(v) < 1e3 for v in pose):
        raise argparse.ArgumentTypeError(f"must be X,Y,THETA (m, m, rad relative to the start), got {text!r}")
    return pose  # type: ignore[return-value]


def cmd_drive(args: argparse.Namespace) -> None:
    from gaitgen.drive.velocity import VelocitySegment

    modes = [args.schedule is not None, args.random is not None, args.goto is not None]
    if sum(modes) != 1:
        raise UsageError("drive: give one of SCHEDULE, --random N or --goto X,Y,THETA")
    if args.schedule is not None and not (args.schedule and isinstance(args.schedule[0], VelocitySegment)):
        if args.engine is not None:
            raise UsageError("drive: --engine drives velocity schedules, --random and --goto, not gait names")
        return _drive_gaits(args)
    from gaitgen.cli.drive_engine import drive_engine

    drive_engine(args)


def _drive_gaits(args: argparse.Namespace) -> None:
    from gaitgen.drive.run import drive, segment_rows, shipped_speed_maps
    from gaitgen.drive.schedule import check_length, check_segments, default_seconds

    segments = args.schedule
    seconds = args.seconds if args.seconds is not None else default_seconds(segments)
    check_length(segments, seconds)
    robot = robot_of(args)
    segments = check_segments(list(segments), f"drive on {robot.biped.name}", robot.biped.name)  # its own results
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
    parser.add_argument("schedule", metavar="SCHEDULE", type=_any_schedule, nargs="?", default=None,
                        help=SCHEDULE_HELP + "; or velocities for the walk engine: 'TIME:VX,VY,YAW[~RAMP_S] ...' "
                             "(m/s, m/s, rad/s), e.g. '0:0.2,0,0 5:0.1,0.1,0.5~1 10:0,0,0'")
    parser.add_argument("--random", type=positive(int, "--random", 1000), default=None, metavar="N",
                        help="the walk engine on N random joystick schedules (a new command every 2-4 s in its box); "
                             "reports falls and the RMS tracking error over every segment's last second")
    parser.add_argument("--goto", type=_pose, default=None, metavar="X,Y,THETA",
                        help="the walk engine walks to this pose (m, m, rad, relative to the start) and stops")
    parser.add_argument("--engine", default=None, metavar="RESULT",
                        help="the walk engine to drive (a result of a gait with a [command] box; default: the shipped walk)")
    parser.add_argument("--seed", type=within(int, "--seed", 0), default=0,
                        help="--random's schedules are drawn from (seed, schedule); default 0")
    parser.add_argument("--seconds", type=positive(float, "--seconds"), default=None,
                        help="length of the run (default: the last segment's start + 6 s); every segment must "
                             "start before it")
    parser.add_argument("--video", metavar="PATH.mp4", type=output("--video", ".mp4"),
                        help="write a video following the robot, the clock and the current command on it")
    parser.add_argument("--plot", metavar="PATH.png", type=output("--plot", ".png"),
                        help="write commanded against measured vx, vy and yaw rate over time")
