"""Keeping the soccer game out of the way: the robot moves freely before kick-off, and is placed by beam.

rcssservermj applies motor commands in every play mode. What differs is the referee
(`games/soccer/sim/soccer_referee.py`): in BeforeKickOff, the mode a fresh server starts in and
keeps until a monitor asks for a kick-off, the game clock stands still (no half-time end), no
robot is relocated for lying on the ground (the "incapable" rule, 15 s under 0.15 m) or for being
in the wrong half, and `(beam x y theta)` is honoured. So gaitgen never starts the game: it beams
the robot where the walk should begin and drives it there. (A monitor connection, port `--mport`,
could also place robots in any mode, `(agent (unum N) (team T) (move x y z theta))`, but it is sent
the scene every second cycle and must keep reading it; not needed while beams work.)

A beam drops the torso at its nominal height (T1: 0.6735 m) with all joints at 0 and zero velocity,
facing theta. The server puts the left team (the first to join) at x = -|x| and turns the right
team's beam by 180 deg; `place` takes world coordinates and checks they are in the team's half.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from gaitgen.errors import UsageError
from gaitgen.rcss.link import RcssLink
from gaitgen.rcss.perception import Perception, RcssProtocolError

FREE_PLAY_MODE = "BeforeKickOff"
BEAM_PLAY_MODES = (FREE_PLAY_MODE, "Goal_Left", "Goal_Right")  # the referee's is_beaming_allowed
PLACED_TOLERANCE_M = 0.1
PLACE_CYCLES = 5


def place(
    link: RcssLink,
    x: float,
    y: float,
    theta_deg: float = 0.0,
    hold: Mapping[str, tuple[float, float, float, float, float]] | None = None,
) -> Perception:
    """Beam the robot to world (x, y) facing theta (deg, 0 = +x, the right team's goal); returns the
    first perception that shows it there (not yet answered: the caller's next cycle starts with it).

    `hold` (joint -> q, dq, kp, kd, tau as in `RcssLink.act`) goes with the beam and with every cycle
    until the robot is seen placed, so the pose's gains are in force from the drop on (the server's
    own default is kp = kd = 1: limp). Raises UsageError outside the beam play modes or for a place in
    the other team's half, RcssProtocolError if the robot is not seen there within 5 cycles.
    """
    perception = link.perceive()
    if perception.play_mode not in BEAM_PLAY_MODES:
        raise UsageError(f"the server honours a beam only in {', '.join(BEAM_PLAY_MODES)}; the play mode is "
                         f"{perception.play_mode!r} (a fresh server stays in {FREE_PLAY_MODE} until a kick-off)")
    left = link.side == "left"
    if (left and x > 0) or (not left and x < 0):
        raise UsageError(f"the {'left' if left else 'right'} team beams into its own half "
                         f"(x {'<=' if left else '>='} 0); got x = {x:g}")
    link.beam(abs(x), y, theta_deg if left else theta_deg - 180.0)
    for _ in range(PLACE_CYCLES):
        if hold:
            link.act(hold)
        link.sync()
        perception = link.perceive()
        pos = perception.torso_pos
        if pos is not None and math.hypot(pos[0] - x, pos[1] - y) < PLACED_TOLERANCE_M:
            return perception
    raise RcssProtocolError(f"beamed to ({x:g}, {y:g}) but the robot was not seen there within {PLACE_CYCLES} "
                            f"cycles (torso at {perception.torso_pos})")
