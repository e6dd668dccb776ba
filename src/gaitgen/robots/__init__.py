"""Robots as data: `load("nao")` gives the compiled model and its interface."""

from __future__ import annotations

from functools import lru_cache

from gaitgen.errors import UsageError
from gaitgen.robots.biped import Biped
from gaitgen.robots.model import RobotModel, compile_robot
from gaitgen.robots.nao import NAO

ROBOTS: dict[str, Biped] = {"nao": NAO}


@lru_cache(maxsize=None)
def load(name: str = "nao") -> RobotModel:
    """The compiled robot (cached: every caller shares one MjModel; make your own MjData)."""
    if name not in ROBOTS:
        raise UsageError(f"unknown robot {name!r} (known: {', '.join(ROBOTS)})")
    return compile_robot(ROBOTS[name])


__all__ = ["ROBOTS", "Biped", "RobotModel", "load"]
