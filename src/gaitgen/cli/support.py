"""What every command shares: the parser that exits 2 on bad input, output helpers, number checks.

Each command module of `gaitgen.cli` exposes `add_commands(subparsers)`; `gaitgen.cli` lists them.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any, Callable

from gaitgen.errors import UsageError


class Parser(argparse.ArgumentParser):
    """argparse that reports bad arguments as one line and exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(f"{self.prog}: {message}")


def emit(summary: dict[str, Any], as_json: bool, human: Callable[[dict[str, Any]], None]) -> None:
    if as_json:
        print(json.dumps(summary))
    else:
        human(summary)


def print_pairs(summary: dict[str, Any]) -> None:
    """One `key  value` line a value; nested tables as dotted keys (lanes.sine.speed_mps), lists joined,
    a list of tables a line each (runs[0]  seed 41, speed_mps 0.45): text, never a Python repr."""
    flat = dict(_flatten(summary))
    width = max(len(k) for k in flat)
    for key, value in flat.items():
        print(f"{key:<{width}}  {_text(value)}")


def _flatten(table: dict[str, Any], prefix: str = ""):
    for key, value in table.items():
        if isinstance(value, dict) and value:
            yield from _flatten(value, f"{prefix}{key}.")
        elif isinstance(value, (list, tuple)) and value and all(isinstance(v, dict) for v in value):
            for k, row in enumerate(value):
                yield f"{prefix}{key}[{k}]", row
        else:
            yield f"{prefix}{key}", value


def _text(value: Any) -> str:
    if isinstance(value, bool) or value is None:
        return "—" if value is None else str(value).lower()
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, (list, tuple)):
        return ", ".join(_text(v) for v in value) or "none"
    if isinstance(value, dict):  # a table inside a list of tables
        return ", ".join(f"{k} {_text(v)}" for k, v in value.items()) or "none"
    return str(value)


def command(sub: argparse._SubParsersAction, name: str, help: str, func: Callable[[argparse.Namespace], None],
            json_help: str | None = "print one JSON object") -> argparse.ArgumentParser:
    """A sub-command that runs `func(args)`, with `--json` unless json_help is None."""
    parser = sub.add_parser(name, help=help, description=help)
    parser.set_defaults(func=func)
    if json_help is not None:
        parser.add_argument("--json", action="store_true", help=json_help)
    parser.add_argument("--robot", metavar="NAME|PATH",
                        help="the robot: nao-h25 (the default), t1, k1, or a robot.toml role map (or an MJCF file with "
                             "one beside it); a command given a result runs the result's robot and refuses another")
    return parser


def robot_of(args: argparse.Namespace):
    """The robot `--robot` names (the Nao if none), loaded; an unknown name or a bad role map is one line."""
    from gaitgen.robots import DEFAULT_ROBOT, load

    return load(getattr(args, "robot", None) or DEFAULT_ROBOT)


def nao_only(args: argparse.Namespace, command: str):
    """The Nao, for the commands that speak NAOqi (the Nao's own middleware); another --robot is refused."""
    from gaitgen.robots import DEFAULT_ROBOT

    robot = robot_of(args)
    if robot.biped.name != DEFAULT_ROBOT:
        raise UsageError(f"gaitgen {command} runs the Nao only (NAOqi is the Nao's), not {robot.biped.name}")
    return robot


def result_of(args: argparse.Namespace, path, policy: bool = False):
    """A result file read with `--robot` as the robot it must be for (if given); with `policy`, a
    trained policy's file (`envs.policy`) too, for the commands that can run one."""
    from gaitgen.results import is_policy, read_result

    if policy and Path(path).suffix == ".json" and is_policy(Path(path)):  # only a policy imports the envs
        try:
            from gaitgen.envs.policy import read_policy
        except ImportError:
            raise UsageError(f"{path} is a trained policy: running one needs the rl extra: "
                             "pip install 'gaitgen[rl]'") from None
        return read_policy(path, getattr(args, "robot", None))
    return read_result(path, getattr(args, "robot", None))
