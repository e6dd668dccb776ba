"""The robot link to RoboCup 3D's MuJoCo soccer server (rcssservermj, pip package rcsssmj 0.2.1).

- `sexp`: the S-expressions of its messages (our own tokenizer: gaitgen never imports the server);
- `joints`: a robot's joint, sensor and actuator names, read from the installed robot.xml;
- `perception`: one cycle's perception in SI units and the robot file's joint names;
- `link`: `RcssLink`, one agent's session (init, perceive, act, sync) in lock step with a sync server;
- `game`: staying in BeforeKickOff, where the robot moves freely, and `place` (a beam);
- `server`: `spawn_server`, a headless server from .venv-rcss on free ports;
- `agent`: `drive`, position targets per cycle with fixed gains, the torso track and a fall.

Only the standard library, numpy and `gaitgen.errors`. docs/rcss.md has the protocol.
"""

from gaitgen.rcss.agent import CYCLE_S, Episode, drive
from gaitgen.rcss.game import FREE_PLAY_MODE, place
from gaitgen.rcss.joints import JointMap, load_joint_map
from gaitgen.rcss.link import RcssLink, RcssLost
from gaitgen.rcss.perception import Perception, RcssProtocolError
from gaitgen.rcss.server import RcssServer, RcssServerError, free_port, spawn_server

__all__ = [
    "CYCLE_S",
    "FREE_PLAY_MODE",
    "Episode",
    "JointMap",
    "Perception",
    "RcssLink",
    "RcssLost",
    "RcssProtocolError",
    "RcssServer",
    "RcssServerError",
    "drive",
    "free_port",
    "load_joint_map",
    "place",
    "spawn_server",
]
