"""`gaitgen walk-service`: the walk engine on a robot, behind a `GaitgenWalk` qi service.

Deploy's path (`naoqi.deploy`): its checks before any motion (the robot's joints, the ALMemory keys
the engine's reflexes and the fall check read, that it stands), wakeUp and the stand pose, then the
10 ms loop with the fall check (rest at once) and the soft stop on SIGINT / SIGTERM or at the end of
`seconds`. The engine stands until a client calls move / moveToward / moveTo; every command it sends
is clipped to the joint ranges and slewed within the servos' speed by the engine's command shaper,
whatever the client asks. moveTo steers by ALMotion.getRobotPosition(True), the robot's odometry.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from gaitgen.drive.velocity import engine_of
from gaitgen.naoqi.deploy import Job, deploy
from gaitgen.naoqi.link import QiLink
from gaitgen.naoqi.plan import sent_joints
from gaitgen.naoqi.walk import SERVICE, GaitgenWalk, ServiceLoop, WalkSession
from gaitgen.results import Result

FOREVER_TICKS = 10**12  # no --seconds: until a signal


def walk_service(result: Result, url: str, timeout: float, seconds: float | None = None,
                 ready: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Serve `result`'s walk engine as GaitgenWalk on the robot at `url`; deploy's summary at the end."""
    engine = engine_of(result, 1, 1.0)[0]
    robot = result.robot
    links: list[QiLink] = []
    session = WalkSession(engine, lambda: links[0].call(links[0].motion, "getRobotPosition", True))
    dt = robot.biped.physics.control_period
    ticks = FOREVER_TICKS if seconds is None else int(round(seconds / dt))
    job = Job(f"walk-service ({result.name})", robot, ServiceLoop(session), list(sent_joints(result.gait, robot)), ticks,
              robot.stand_ctrl.copy(), np.array([1.0, 0.0]), bool(engine.keys))

    def setup(link: QiLink) -> Callable[[dict[str, Any] | None], None]:
        links.append(link)
        link.session.registerService(SERVICE, GaitgenWalk(session))
        if ready is not None:
            ready(SERVICE)
        return teardown

    def teardown(summary: dict[str, Any] | None) -> None:
        """Before the link closes: a moveTo still pending fails with why, instead of a lost connection."""
        if summary is not None and summary["fell"]:
            session.fell()
        else:
            session.end("ALMotion::moveTo: stopped (the walk service is ending)")
        finished, session.finished = session.finished, []
        for callback in finished:
            callback()

    summary = deploy(job, url, timeout, setup)
    return {**summary, "service": SERVICE, "engine": result.name}
