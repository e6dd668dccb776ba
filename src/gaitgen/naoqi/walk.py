"""ALMotion's walk calls in front of the walk engine: `move`, `moveToward`, `moveTo`, `stopMove`,
`moveIsActive`, `getRobotVelocity`, with NAOqi's semantics and units.

    move(x, y, theta)           m/s, m/s, rad/s in the robot's frame, until the next call
    moveToward(x, y, theta)     -1..1 of the engine's box on each axis (its caps)
    moveTo(x, y, theta)         walk to a pose relative to the robot now, return on arrival (blocking)
    stopMove()                  (0, 0, 0): the stepping fades out
    moveIsActive()              stepping (until the stop's fade is over)
    getRobotVelocity()          the velocity the engine follows now (its slewed command)

A `WalkSession` is one robot's engine behind a lock: qi threads call the methods, the 10 ms loop
calls it as its `Controller`. naoqi-sim's ALMotion answers these calls with it, and `gaitgen
walk-service` registers them as the `GaitgenWalk` service on a robot (run by deploy's loop, its
checks, safety and soft stop). A bad command (not 3 numbers, not finite, outside the box) is
refused with one line and changes nothing. moveTo steers by the robot's odometry (`pose`:
getRobotPosition(True)); a fall or a stop ends it with an error.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

import numpy as np
import qi

from gaitgen.control.walk import WalkEngine
from gaitgen.drive.velocity import GoalPlanner
from gaitgen.errors import UsageError
from gaitgen.naoqi.names import NaoqiError

SERVICE = "GaitgenWalk"


def _numbers(method: str, x: Any, y: Any, theta: Any) -> np.ndarray:
    try:
        values = np.array([float(x), float(y), float(theta)])
    except (TypeError, ValueError):
        raise NaoqiError(f"ALMotion::{method}: x, y and theta must be numbers, got {x!r}, {y!r}, {theta!r}") from None
    if not np.all(np.isfinite(values)):
        raise NaoqiError(f"ALMotion::{method}: x, y and theta must be finite, got {x!r}, {y!r}, {theta!r}")
    return values


class WalkSession:
    """One robot's walk engine (a `Controller`, one row) and the ALMotion walk calls on it."""

    rows = 1

    def __init__(self, engine: WalkEngine, pose: Callable[[], Any]) -> None:
        self.engine, self.pose = engine, pose
        engine.command(np.zeros(3))  # standing; from now on it follows the calls, not a timeline's schedule
        self.keys = engine.keys
        self.lock = threading.Lock()
        self._goal: GoalPlanner | None = None
        self._on_goal: tuple[Callable[[], None], Callable[[str], None]] | None = None
        self._tick = 0
        self.finished: list[Callable[[], None]] = []  # callbacks the loop runs after its tick (outside locks)

    # ---- the calls (any thread)
    def move(self, x: Any, y: Any, theta: Any) -> None:
        self._set("move", _numbers("move", x, y, theta))

    def moveToward(self, x: Any, y: Any, theta: Any) -> None:  # noqa: N802 (ALMotion's name)
        u = _numbers("moveToward", x, y, theta)
        if not np.all(np.abs(u) <= 1.0):
            raise NaoqiError(f"ALMotion::moveToward: each of x, y, theta must be within -1..1, got "
                             f"{', '.join(f'{v:g}' for v in u)}")
        self._set("moveToward", self.engine.box.normalised(u))

    def moveTo(self, x: Any, y: Any, theta: Any, done: Callable[[], None], failed: Callable[[str], None]) -> None:  # noqa: N802
        goal = _numbers("moveTo", x, y, theta)
        start = np.asarray(self.pose(), dtype=float)
        with self.lock:
            self._end_goal("ALMotion::moveTo: replaced by another move")
            self._goal = GoalPlanner(self.engine, goal, start)
            self._on_goal = (done, failed)

    def stopMove(self) -> None:  # noqa: N802
        with self.lock:
            self._end_goal("ALMotion::moveTo: stopped by stopMove")
            self.engine.command(np.zeros(3))

    def moveIsActive(self) -> bool:  # noqa: N802
        with self.lock:
            return self.active  # asked to move (from the call on, not the next tick) or still fading out

    def getRobotVelocity(self) -> list[float]:  # noqa: N802
        with self.lock:
            return [float(v) for v in self.engine.current[0]]

    def _set(self, method: str, velocity: np.ndarray) -> None:
        try:
            self.engine.box.check(velocity)
        except UsageError as error:
            raise NaoqiError(f"ALMotion::{method}: {error}") from None
        with self.lock:
            self._end_goal(f"ALMotion::moveTo: replaced by {method}")
            self.engine.command(velocity)

    def _end_goal(self, why: str | None) -> None:
        """(lock held) End a pending moveTo: arrived (why None) or not."""
        if self._on_goal is not None:
            done, failed = self._on_goal
            self.finished.append(done if why is None else (lambda: failed(why)))
        self._goal, self._on_goal = None, None

    # ---- the 10 ms loop (its Controller)
    def __call__(self, tick: int, readings: np.ndarray | None) -> np.ndarray:
        goal = self._goal
        pose = self.pose() if goal is not None else None  # odometry outside the lock (a qi call on the robot)
        with self.lock:
            if self._goal is not None and self._goal is goal:
                self.engine.command(goal.next_command(self._tick, pose))
                if goal.arrived_tick is not None and not self.engine.walking[0]:
                    self._end_goal(None)  # arrived and the stepping has faded out: moveTo returns
            command = self.engine(self._tick, readings)  # the engine's own clock: ticks since the session began
            self._tick += 1
            return command

    @property
    def active(self) -> bool:
        """Whether the engine drives the joints now (a move, or the fade of its stop)."""
        return bool(self.engine.walking[0] or self._goal is not None or np.any(self.engine.wanted))

    def fell(self) -> None:
        """A fall: a pending moveTo fails, the engine is asked to stop."""
        with self.lock:
            self._end_goal("ALMotion::moveTo: the robot fell")
            self.engine.command(np.zeros(3))

    def end(self, why: str) -> None:
        """A pending moveTo fails with `why` (the service ends)."""
        with self.lock:
            self._end_goal(why)

    def stop(self) -> float:
        with self.lock:
            self._end_goal("ALMotion::moveTo: stopped (the walk service is ending)")
            return self.engine.stop()


def _failed(message: str) -> Any:
    promise = qi.Promise()
    promise.setError(message)
    return promise.future()


@qi.multiThreaded()
class GaitgenWalk:
    """The `GaitgenWalk` qi service: ALMotion's walk calls on a `WalkSession` (any NAOqi client calls it)."""

    def __init__(self, session: WalkSession) -> None:
        self._session = session

    @qi.nobind
    def _do(self, body: Callable[[], Any]) -> Any:
        try:
            return body()
        except NaoqiError as error:
            return _failed(str(error))

    def move(self, x, y, theta):
        return self._do(lambda: self._session.move(x, y, theta))

    def moveToward(self, x, y, theta):  # noqa: N802
        return self._do(lambda: self._session.moveToward(x, y, theta))

    def moveTo(self, x, y, theta):  # noqa: N802
        promise = qi.Promise()
        failed = self._do(lambda: self._session.moveTo(x, y, theta, lambda: promise.setValue(None), promise.setError))
        return promise.future() if failed is None else failed

    def stopMove(self):  # noqa: N802
        return self._do(self._session.stopMove)

    def moveIsActive(self):  # noqa: N802
        return self._do(self._session.moveIsActive)

    def getRobotVelocity(self):  # noqa: N802
        return self._do(self._session.getRobotVelocity)


class ServiceLoop:
    """A WalkSession as deploy's `Controller`: after each tick, the moveTo futures it finished are completed."""

    rows = 1

    def __init__(self, session: WalkSession) -> None:
        self.session, self.keys = session, session.keys

    def __call__(self, tick: int, readings: np.ndarray | None) -> np.ndarray:
        command = self.session(tick, readings)
        finished, self.session.finished = self.session.finished, []
        for callback in finished:
            callback()
        return command

    def stop(self) -> float:
        return self.session.stop()
