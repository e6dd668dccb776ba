"""Robots as data, one folder a robot (as in MuJoCo Menagerie): `load("nao-h25")`, `load("t1")` or
`load("path/robot.toml")` gives the compiled model and its interface.

The Nao is built from its data table (`robots.nao`); every other robot is an MJCF file plus a
role map (`robots/<name>/robot.toml`, `robots.rolemap`), and a user's robot is the path of its own
role map (or of an MJCF file with `robot.toml` beside it). Only the command line picks a default
robot (`DEFAULT_ROBOT`); everything below it is given one.
"""

from __future__ import annotations

import dataclasses
from functools import lru_cache
from importlib import resources
from pathlib import Path

from gaitgen.errors import UsageError
from gaitgen.robots.biped import Biped
from gaitgen.robots.model import RobotModel, compile_robot
from gaitgen.robots.nao import NAO
from gaitgen.robots.rolemap import read_rolemap

DEFAULT_ROBOT = NAO.name
ROLEMAP = "robot.toml"


def robot_names() -> tuple[str, ...]:
    """The robots gaitgen ships: the Nao and every folder here with a role map."""
    folders = sorted(p.name for p in resources.files("gaitgen.robots").iterdir() if (p / ROLEMAP).is_file())
    return (NAO.name, *folders)


def robot_key(key: str) -> str:
    """The one spelling of a robot: its name if shipped, else its role map's absolute path (an MJCF
    file's is the robot.toml beside it); anything else is one line naming the known robots."""
    if key in robot_names():
        return key
    path = Path(key)
    if path.suffix == ".xml":
        path = path.with_name(ROLEMAP)
        if not path.is_file():
            raise UsageError(f"robot {key}: an MJCF file needs its role map beside it ({path} does not exist)")
    if path.suffix != ".toml":
        raise UsageError(f"unknown robot {key!r} (known: {', '.join(robot_names())}; or the path of a robot.toml)")
    return str(path.resolve())


@lru_cache(maxsize=None)
def biped(key: str) -> Biped:
    """The robot a name or a path names, read and checked (not compiled)."""
    key = robot_key(key)
    if key == NAO.name:
        return NAO
    if key in robot_names():
        return read_rolemap(Path(str(resources.files("gaitgen.robots") / key / ROLEMAP)))
    return read_rolemap(Path(key))


@lru_cache(maxsize=None)
def _load(key: str) -> RobotModel:
    return dataclasses.replace(compile_robot(biped(key)), key=key)


def load(key: str) -> RobotModel:
    """The compiled robot (cached: every caller shares one MjModel; make your own MjData)."""
    return _load(robot_key(key))


__all__ = ["DEFAULT_ROBOT", "Biped", "RobotModel", "biped", "load", "robot_key", "robot_names"]
