"""Commands for a Nao over NAOqi: `naoqi-sim` (the simulated Nao served over qi) and `deploy`."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

from gaitgen.cli.drive import _schedule
from gaitgen.cli.playback import output
from gaitgen.cli.support import command, emit, nao_only, print_pairs
from gaitgen.errors import UsageError
from gaitgen.options import positive


def _need_qi() -> None:
    try:
        import qi  # noqa: F401
    except ImportError:
        raise UsageError("this command needs the qi package: pip install 'gaitgen[nao]'") from None


def cmd_naoqi_sim(args: argparse.Namespace) -> None:
    from gaitgen.naoqi.names import check_url

    check_url(args.listen)
    _need_qi()
    from gaitgen.naoqi.qilog import stdout_to_stderr
    from gaitgen.naoqi.services import serve
    robot = nao_only(args, "naoqi-sim")
    stdout_to_stderr()  # libqi's log lines: stderr
    ready = sys.stderr if args.json else sys.stdout  # --json: the summary is stdout's only line
    summary = serve(robot, args.listen, args.seconds, lambda url: print(f"READY {url}", file=ready, flush=True),
                    tuple(args.hide_key), args.video, _engine(args.engine))

    def human(s: dict[str, Any]) -> None:
        print(f"served {s['seconds']:g} s at {s['url']}: {s['ticks']} ticks, {s['late_ticks']} late (> 5 ms), "
              f"worst {s['worst_lateness_ms']:.1f} ms; {'fell' if s['fell'] else 'did not fall'}")
        if "video" in s:
            print(f"wrote {s['video']} ({s['video_frames']} frames)")

    emit(summary, args.json, human)
    # libqi's threads can abort the interpreter's teardown ("terminate called without an active
    # exception") once a client has been connected: the summary is out, so leave at once
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


def _engine(name: str):
    """The walk engine behind ALMotion's move calls: a result of a [command] gait; "none" for no engine."""
    if name == "none":
        return None
    from gaitgen.drive.velocity import engine_of
    from gaitgen.results import read_result

    return engine_of(read_result(name), 1, 1.0)[0]


def _add_naoqi_sim(sub: argparse._SubParsersAction) -> None:
    parser = command(sub, "naoqi-sim", "serve the simulated Nao over NAOqi (qi): ALMotion and ALMemory, real time",
                     cmd_naoqi_sim, json_help="at exit, print one JSON object (ticks, lateness, fall)")
    parser.add_argument("--listen", default="tcp://127.0.0.1:9559", metavar="tcp://HOST:PORT",
                        help="where to listen (default tcp://127.0.0.1:9559, NAOqi's port)")
    parser.add_argument("--seconds", type=positive(float, "--seconds"), default=None,
                        help="stop after this many seconds (default: until Ctrl-C / SIGTERM)")
    parser.add_argument("--video", metavar="PATH.mp4", type=output("--video", ".mp4"),
                        help="film the robot (a camera that follows it, 25 frames/s), written when serving ends")
    parser.add_argument("--engine", default="walk", metavar="RESULT",
                        help="the walk engine that answers ALMotion.move / moveToward / moveTo / stopMove (default: the "
                             "shipped walk; 'none': move calls are refused)")
    parser.add_argument("--hide-key", action="append", default=[], metavar="KEY",
                        help="answer this ALMemory key as unknown, as a robot without that sensor (repeatable; "
                             "to test a deploy's sensor check)")


def cmd_deploy(args: argparse.Namespace) -> None:
    from gaitgen.naoqi.plan import make_plan, print_plan
    from gaitgen.results import read_result

    robot = nao_only(args, "deploy")
    if (args.result is None) == (args.schedule is None):
        raise UsageError("deploy needs either RESULT.json or --schedule SCHEDULE (not both)")
    if args.schedule is not None:
        plan = _schedule_plan(robot, args)
        if args.dry_run:
            emit(plan.summary(), args.json, print_pairs)
            return
    else:
        plan = make_plan(robot, read_result(Path(args.result), robot.key), 10.0 if args.seconds is None else args.seconds)
    if args.dry_run:
        if args.json:
            emit(plan.summary(), True, print_pairs)
        else:
            print_plan(plan)
        return
    _need_qi()
    from gaitgen.errors import Interrupted
    from gaitgen.naoqi.deploy import deploy, gait_job
    from gaitgen.naoqi.link import RobotLost
    from gaitgen.naoqi.qilog import stdout_to_stderr
    from gaitgen.naoqi.schedule import schedule_job

    stdout_to_stderr()  # libqi's log lines (QI_LOG_LEVEL): stderr
    try:
        summary = deploy(schedule_job(plan) if args.schedule is not None else gait_job(plan), args.url, args.timeout)
    except RobotLost as lost:
        print(f"error: {lost}", file=sys.stderr)
        raise SystemExit(1) from None

    def human(s: dict[str, Any]) -> None:
        print(f"{s['gait']} on {s['url']}: {s['distance_m']:.2f} m along the target in {s['seconds']:.2f} s, "
              f"stopped by {s['stopped_by']}{', fell' if s['fell'] else ''}; {s['ticks']} ticks, "
              f"{s['late_ticks']} late (> 5 ms), worst {s['worst_lateness_ms']:.1f} ms")

    emit(summary, args.json, human)
    if summary["fell"]:  # a deploy that ends in a fall failed, whatever the summary says
        sys.stdout.flush()
        print(f"error: the robot fell {summary['seconds']:.2f} s into the run at {summary['url']}; the gait was "
              f"stopped and the robot rested (crouch, stiffness off)", file=sys.stderr)
        raise SystemExit(1)
    if summary["stopped_by"] == "signal":
        raise Interrupted("interrupted: the gait was faded out and the robot crouched (rest)")


def _schedule_plan(robot, args: argparse.Namespace):
    """A `gaitgen drive` schedule as deploy's tick source: the same Driver `drive` simulates, its whole
    stream checked as a result's plan is (`naoqi.schedule`)."""
    from gaitgen.drive.run import shipped_speed_maps
    from gaitgen.drive.schedule import check_length, default_seconds
    from gaitgen.naoqi.schedule import schedule_plan

    segments = args.schedule
    seconds = args.seconds if args.seconds is not None else default_seconds(segments)
    check_length(segments, seconds)
    speeds = shipped_speed_maps(robot, list(dict.fromkeys(s.command for s in segments if s.speed is not None)))
    return schedule_plan(robot, segments, seconds, speeds)


def _add_deploy(sub: argparse._SubParsersAction) -> None:
    parser = command(sub, "deploy", "run a result's gait on a Nao (or naoqi-sim) over NAOqi", cmd_deploy)
    parser.add_argument("result", metavar="RESULT.json", nargs="?", help="a result (or a shipped result's name)")
    parser.add_argument("--schedule", metavar="SCHEDULE", type=_schedule, default=None,
                        help="instead of a result: a `gaitgen drive` schedule, driven by the same controller")
    parser.add_argument("--url", default="tcp://127.0.0.1:9559", metavar="tcp://HOST:PORT",
                        help="the robot's NAOqi (default tcp://127.0.0.1:9559)")
    parser.add_argument("--seconds", type=positive(float, "--seconds"), default=None,
                        help="seconds of gait after its settle (default 10; a schedule: its last start + 6 s)")
    parser.add_argument("--dry-run", action="store_true", help="check and print the plan; send nothing")
    parser.add_argument("--timeout", type=positive(float, "--timeout"), default=2.0,
                        help="seconds a robot may take to answer a call before it counts as lost (default 2)")


def cmd_walk_service(args: argparse.Namespace) -> None:
    from gaitgen.drive.velocity import ENGINE_RESULT, engine_of
    from gaitgen.naoqi.names import check_url
    from gaitgen.results import read_result

    check_url(args.url)
    result = read_result(args.engine or ENGINE_RESULT)
    engine_of(result, 1, 1.0)  # not a walk engine: one line, before connecting
    _need_qi()
    from gaitgen.naoqi.link import RobotLost
    from gaitgen.naoqi.qilog import stdout_to_stderr
    from gaitgen.naoqi.walk_service import walk_service

    stdout_to_stderr()
    ready = sys.stderr if args.json else sys.stdout
    try:
        summary = walk_service(result, args.url, args.timeout, args.seconds,
                               lambda name: print(f"READY {name} at {args.url}", file=ready, flush=True))
    except RobotLost as lost:
        print(f"error: {lost}", file=sys.stderr)
        raise SystemExit(1) from None

    def human(s: dict[str, Any]) -> None:
        print(f"{s['service']} ({s['engine']}) on {s['url']}: {s['seconds']:.2f} s, stopped by {s['stopped_by']}"
              f"{', fell' if s['fell'] else ''}; {s['ticks']} ticks, {s['late_ticks']} late (> 5 ms)")

    emit(summary, args.json, human)
    sys.stdout.flush()
    if summary["fell"]:
        print(f"error: the robot fell {summary['seconds']:.2f} s into the walk service at {summary['url']}; it rested",
              file=sys.stderr)
        raise SystemExit(1)


def _add_walk_service(sub: argparse._SubParsersAction) -> None:
    parser = command(sub, "walk-service", "run the walk engine on a Nao (or naoqi-sim) in deploy's 10 ms loop, behind a "
                     "GaitgenWalk qi service with ALMotion's move, moveToward, moveTo, stopMove, moveIsActive and "
                     "getRobotVelocity", cmd_walk_service)
    parser.add_argument("--url", default="tcp://127.0.0.1:9559", metavar="tcp://HOST:PORT",
                        help="the robot's NAOqi (default tcp://127.0.0.1:9559)")
    parser.add_argument("--engine", default=None, metavar="RESULT",
                        help="the walk engine (a result of a [command] gait; default: the shipped walk)")
    parser.add_argument("--seconds", type=positive(float, "--seconds"), default=None,
                        help="serve this long, then the soft stop and rest (default: until Ctrl-C / SIGTERM)")
    parser.add_argument("--timeout", type=positive(float, "--timeout"), default=2.0,
                        help="seconds a robot may take to answer a call before it counts as lost (default 2)")


def add_commands(sub: argparse._SubParsersAction) -> None:
    for add in (_add_naoqi_sim, _add_deploy, _add_walk_service):
        add(sub)
