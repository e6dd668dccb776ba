"""`gaitgen drive` on the walk engine: a velocity schedule, --random N schedules, or --goto X,Y,THETA."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from gaitgen.cli.support import emit, result_of
from gaitgen.errors import UsageError

RANDOM_SECONDS, GOTO_SECONDS = 60.0, 40.0  # the defaults of --random's schedules and of a --goto's time limit


def drive_engine(args: argparse.Namespace) -> None:
    from gaitgen.drive.velocity import (
        ENGINE_RESULT,
        engine_of,
        goto,
        random_schedules,
        rms,
        run_schedules,
        segment_table,
    )

    result = result_of(args, args.engine or ENGINE_RESULT)
    engine_of(result, 1, 1.0)  # a result that is no walk engine: one line, before anything runs
    box = result.gait.command
    if args.goto is not None:
        out = goto(result, args.goto, args.seconds or GOTO_SECONDS, keep_qpos=args.video is not None)
        traj = out.pop("traj")
        out["engine"] = result.name
        _media(args, result, traj, None, out["seconds"] or args.seconds or GOTO_SECONDS, out)
        return emit(out, args.json, _human_goto)
    if args.random is not None:
        seconds = args.seconds or RANDOM_SECONDS
        schedules = random_schedules(box, args.random, seconds, args.seed)
    else:
        schedules = [args.schedule]
        for segment in args.schedule:
            box.check(segment.command, f"schedule: {segment.at:g}:{','.join(f'{v:g}' for v in segment.command)}")
        seconds = args.seconds or args.schedule[-1].at + 6.0
        late = [s for s in args.schedule if s.at >= seconds]
        if late:
            raise UsageError(f"schedule: the segment at {late[0].at:g} s starts after the run's end ({seconds:g} s, "
                             "--seconds): every segment must start before it")
    traj = run_schedules(result, schedules, seconds, keep_qpos=args.video is not None)
    table = segment_table(traj, schedules, seconds)
    falls = [k for k in range(len(schedules)) if traj.fall_step[k] >= 0]
    summary: dict[str, Any] = {"engine": result.name, "seconds": seconds, "schedules": len(schedules),
                               "falls": len(falls), "fell_schedules": falls, **rms(table), "segments": table}
    if args.random is None:
        summary["fell"] = bool(falls)
        step = int(traj.fall_step[0])
        summary["fall_time_s"] = None if step < 0 else round((step + 1) * traj.timestep, 3)
    _media(args, result, traj, schedules[0], seconds, summary)
    emit(summary, args.json, _human)


def _media(args: argparse.Namespace, result, traj, schedule, seconds: float, summary: dict[str, Any]) -> None:
    """--plot (commanded against measured: a schedule's first row) and --video (the first row, followed)."""
    if args.plot is not None and schedule is not None:
        from gaitgen.drive.media import save_velocity_plot

        save_velocity_plot(traj, schedule, seconds, args.plot)
        summary["plot"] = str(args.plot)
    if args.video is not None:
        from gaitgen.playback.replay import video_frames
        from gaitgen.sim.render import VIDEO_FPS, frames, save_video

        qpos = video_frames(traj.rows(np.array([0])))
        summary["video_frames"] = save_video(frames(result.robot, qpos), args.video, VIDEO_FPS, total=len(qpos))
        summary["video"] = str(args.video)


def _human(s: dict[str, Any]) -> None:
    print(f"walk engine {s['engine']}: {s['schedules']} schedule(s) of {s['seconds']:g} s, {s['falls']} fell; "
          "velocities in the robot's frame over each segment's last second")
    print(f"{'#':>3}  {'t0 (s)':>6}  {'commanded vx, vy, yaw':>24}  {'measured vx, vy, yaw':>24}")
    for row in s["segments"]:
        wanted = ", ".join(f"{v:+.2f}" for v in row["command"])
        got = "fell" if row["vx"] is None else ", ".join(f"{row[k]:+.2f}" for k in ("vx", "vy", "yaw_rate"))
        print(f"{row['schedule']:>3}  {row['t0']:>6.1f}  {wanted:>24}  {got:>24}")
    cells = [f"{axis} {s['rms_' + axis]:.3f}" if s["rms_" + axis] is not None else f"{axis} —" for axis in ("vx", "vy", "yaw")]
    print(f"RMS tracking error (m/s, m/s, rad/s): {', '.join(cells)}")
    _wrote(s)


def _wrote(s: dict[str, Any]) -> None:
    for key in ("plot", "video"):
        if key in s:
            print(f"wrote {s[key]}")


def _human_goto(s: dict[str, Any]) -> None:
    x, y, theta = s["goal"]
    state = "fell" if s["fell"] else (f"arrived after {s['seconds']:.1f} s" if s["seconds"] is not None else "did not arrive")
    print(f"walk engine {s['engine']} to ({x:g} m, {y:g} m, {theta:g} rad): {state}; "
          f"ended {s['error_m'] * 100:.1f} cm and {s['error_rad']:.3f} rad from the goal")
    _wrote(s)
