"""The robot alone as an `MjSpec`, whichever way it comes: built from a table, or read from MJCF."""

from __future__ import annotations

import mujoco

from gaitgen.robots.biped import Biped, table_spec
from gaitgen.robots.mjcf import mjcf_spec
from gaitgen.robots.servo import ServoSettings


def build_spec(biped: Biped, servo: ServoSettings | None = None) -> mujoco.MjSpec:
    """The robot: links, joints, servos, sensors, a tracking camera; no floor, light or options.

    A scene (`gaitgen.robots.scene`) puts one or more of these on a floor, as MuJoCo Menagerie's
    scene files include a robot file.
    """
    return mjcf_spec(biped, servo) if biped.mjcf else table_spec(biped, servo)
