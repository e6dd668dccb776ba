"""`gaitgen rcss-agent`: walk a result in RoboCup 3D's MuJoCo server (rcssservermj), as a league agent."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from gaitgen.cli.support import command, emit, print_pairs, result_of
from gaitgen.errors import UsageError
from gaitgen.options import positive, within


def cmd_rcss_agent(args: argparse.Namespace) -> None:
    from gaitgen.rcss.link import RcssLink
    from gaitgen.rcss.play import league_robot, play, replay_distance
    from gaitgen.rcss.server import RcssServerError, spawn_server

    result = result_of(args, Path(args.result))
    league_robot(result)  # a robot the server does not run is refused before anything starts
    if args.spawn and args.port is not None:
        raise UsageError("rcss-agent: --spawn starts its own server on a free port; leave out --port")

    def run(host: str, port: int):
        with RcssLink().connect(host, port, timeout=args.timeout) as link:
            return play(result, link, args.seconds)

    try:
        if args.spawn:
            with spawn_server() as server:
                agent = run(server.host, server.port)
        else:
            agent = run(args.host, args.port or 60000)
    except (RcssServerError, ConnectionError) as error:  # no server there, or it went away: one line
        raise UsageError(f"rcss-agent: {str(error).strip().splitlines()[0]}") from None
    replay_m, replay_fell = replay_distance(result, args.seconds)
    summary: dict[str, Any] = {
        "result": str(result.path), "robot": result.robot.biped.name, "seconds": args.seconds,
        "distance_m": agent.distance_m, "replay_distance_m": replay_m,
        "ratio": agent.distance_m / replay_m if replay_m > 0 else None,
        "fell": agent.fell, "fall_time_s": agent.fell_at_s, "replay_fell": replay_fell,
        "cycles": agent.cycles, "start_xyz": list(agent.start_xyz), "end_xyz": list(agent.end_xyz),
    }
    emit(summary, args.json, print_pairs)


def add_commands(sub: argparse._SubParsersAction) -> None:
    parser = command(sub, "rcss-agent", "walk a result (a T1 or K1 gait) in RoboCup 3D's MuJoCo server as a "
                     "league agent; the distance the server measured against gaitgen's replay", cmd_rcss_agent)
    parser.add_argument("result", metavar="RESULT", help="a best.json (or a shipped result's name) of the t1 or k1")
    parser.add_argument("--host", default="127.0.0.1", help="the server's host (default 127.0.0.1)")
    parser.add_argument("--port", type=within(int, "--port", 1, 65535), help="its agent port (default 60000)")
    parser.add_argument("--spawn", action="store_true",
                        help="start a headless server (sync, no render, no real time) from .venv-rcss on a free port, "
                             "and stop it at the end (scripts/rcss-server-env.sh makes .venv-rcss)")
    parser.add_argument("--seconds", type=positive(float, "--seconds", 600.0), default=20.0,
                        help="walk this long after the gait's settle (default 20)")
    parser.add_argument("--timeout", type=positive(float, "--timeout"), default=10.0,
                        help="s to wait for the server to answer (default 10)")
