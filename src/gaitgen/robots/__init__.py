"""Robots as data, registered by one name each (the biped's own): `load("nao-h25")` gives the compiled model and its
interface. Only the command line picks a default robot (`DEFAULT_ROBOT`); everything below it is given one."""

from __future__ import annotations

from functools import lru_cache

from gaitgen.errors import UsageError
from gaitgen.robots.biped import Biped
from gaitgen.robots.model import RobotModel, compile_robot
from gaitgen.robots.nao import NAO

ROBOTS: dict[str, Biped] = {NAO.name: NAO}
DEFAULT_ROBOT = NAO.name


@lru_cache(maxsize=None)
def load(name: str) -> RobotModel:
    """The compiled robot (cached: every caller shares one MjModel; make your own MjData)."""
    if name not in ROBOTS:
        raise UsageError(f"unknown robot {name!r} (known: {', '.join(ROBOTS)})")
    return compile_robot(ROBOTS[name])


__all__ = ["DEFAULT_ROBOT", "ROBOTS", "Biped", "RobotModel", "load"]
