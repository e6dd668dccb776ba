"""`gaitgen transfer`: a result's gait in MuJoCo and in a second physics engine, side by side."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from gaitgen.cli.support import command, emit, result_of
from gaitgen.errors import UsageError
from gaitgen.options import positive

ENGINES = ("pybullet",)


def cmd_transfer(args: argparse.Namespace) -> None:

    result = result_of(args, Path(args.result), policy=True)  # a bad file is refused before any engine starts
    if result.robot.biped.mjcf:
        raise UsageError(f"transfer: PyBullet is built from a robot's link table (the Nao's); {result.robot.biped.name} "
                         f"is an MJCF file (its second engine is the league's server: gaitgen rcss-agent)")
    try:
        from gaitgen.checks.transfer import transfer
    except ImportError as error:
        raise UsageError(f"--engine {args.engine} needs PyBullet ({error}): pip install 'gaitgen[pybullet]'") from None
    summary: dict[str, Any] = {"name": result.name, "gait": result.gait.name, "seconds": args.seconds,
                               "engine": args.engine, **transfer(result, args.seconds)}

    def human(s: dict[str, Any]) -> None:
        how = ("the same CPG and feedback, reading each engine's sensors every tick" if result.closed_loop
               else "the same open-loop commands in both engines")
        if result.walk_command is not None:  # a walk engine walks one command in both, not its validation schedule
            how += ", its default command (vx, vy, yaw) = (" + ", ".join(f"{v:g}" for v in result.walk_command) + ")"
        print(f"{s['gait']} ({s['name']}) over {s['seconds']:g} s, {how}")
        print(f"{'engine':<9}  {'speed (m/s)':>11}  {'distance (m)':>12}  {'drift (m)':>9}  {'heading (rad)':>13}  fall")
        for engine in ("mujoco", s["engine"]):
            row = s[engine]
            fall = f"fell at {row['fall_time_s']:.2f} s" if row["fell"] else "no fall"
            if row["failure"]:
                fall = row["failure"]
            print(f"{engine:<9}  {row['speed_mps']:>11.3f}  {row['distance_m']:>12.3f}  {row['drift_m']:>9.3f}  "
                  f"{row['heading_change_rad']:>+13.2f}  {fall}")
        ratio = s["speed_ratio"]
        what = "yaw rate" if s["ratio_of"] == "yaw_rate_rps" else "speed"
        print(f"{what} ratio {s['engine']} / mujoco: " + (f"n/a (no MuJoCo {what})" if ratio is None else f"{ratio:.2f}"))

    emit(summary, args.json, human)


def add_commands(sub: argparse._SubParsersAction) -> None:
    parser = command(sub, "transfer", "run a result's gait in MuJoCo and in a second physics engine, side by side",
                     cmd_transfer)
    parser.add_argument("result", metavar="RESULT.json")
    parser.add_argument("--engine", required=True, choices=ENGINES,
                        help="the second engine (PyBullet: pip install 'gaitgen[pybullet]')")
    parser.add_argument("--seconds", type=positive(float, "--seconds"), default=30.0, help="episode (default 30)")
