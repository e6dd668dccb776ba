"""ALMotion and ALMemory over `qi` in front of a `SimNao`, and `serve` (`gaitgen naoqi-sim`).

A plain `qi.Session` listens standalone (it is its own service directory) and registers the two
services; the physics runs on its own thread. Methods are untyped (qi passes any value) and
normalise their arguments the way NAOqi does (a name or a list, one value or one per joint).
Blocking calls (wakeUp, rest, angleInterpolation) return a future the physics thread completes,
so no qi worker thread waits. A refused call returns a failed future: the client gets a
RuntimeError with exactly the message (`names.NaoqiError`). Every value sent is plain Python.

Test hook, not a NAOqi key: ALMemory `gaitgen/Calls` is the list of ALMotion methods called so
far, in order (a test checks that a refused deploy made no motion call); `gaitgen/Timing` the
physics thread's tick figures; `gaitgen/Fallen` (sensing.keys.FALL_KEY) the fall flag now.
`serve(..., hidden=KEYS)` (`naoqi-sim --hide-key`) answers those keys as unknown: a robot that
lacks a sensor, for testing a deploy's sensor check.
"""

from __future__ import annotations

import re
import signal
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import qi

from gaitgen.errors import UsageError
from gaitgen.naoqi.names import BodyNames, NaoqiError, check_url, plain, values
from gaitgen.naoqi.qilog import quiet
from gaitgen.naoqi.simulator import SimNao
from gaitgen.naoqi.walk import WalkSession
from gaitgen.robots import RobotModel
from gaitgen.sensing.keys import FALL_KEY
from gaitgen.sim.render import VIDEO_FPS, frame_stride, frames, save_video

CALLS_KEY = "gaitgen/Calls"
TIMING_KEY = "gaitgen/Timing"
WAKE_S, REST_S = 1.0, 1.5
# rest() holds the crouch, stiff, this long before it goes limp: whatever motion the robot came in with
# (a soft stop ends at any phase of the gait) dies out first, so the limp crouch does not tip
REST_HOLD_S = 0.5


def _failed(message: str) -> Any:
    promise = qi.Promise()
    promise.setError(message)
    return promise.future()


class _Service:
    def __init__(self, sim: SimNao, names: BodyNames, calls: list[str]) -> None:
        self._sim, self._names, self._calls = sim, names, calls

    @qi.nobind
    def _do(self, method: str, body: Callable[[], Any]) -> Any:
        self._calls.append(method)
        try:
            with self._sim.lock:
                return plain(body())
        except NaoqiError as error:
            return _failed(str(error))

    @qi.nobind
    def _motors(self, method: str, names: Any) -> tuple[list[str], np.ndarray]:
        joints = self._names.joints(method, names)
        return joints, self._names.motors(joints)

    @qi.nobind
    def _blocking(self, method: str, start: Callable[[Callable[[], None]], None]) -> Any:
        """Start a task whose end completes the returned future (the client's call blocks until then)."""
        promise = qi.Promise()
        failed = self._do(method, lambda: start(lambda: promise.setValue(None)))
        return promise.future() if failed is None else failed


@qi.multiThreaded()
class ALMotion(_Service):
    def wakeUp(self):
        sim = self._sim
        motors = np.arange(sim.model.nu)

        def start(done):
            sim.set_stiffness(motors, np.ones(len(motors)))
            sim.pose_task(sim.robot.stand_ctrl, WAKE_S, done)

        return self._blocking("wakeUp", start)

    def rest(self):
        sim = self._sim
        motors = np.arange(sim.model.nu)

        def start(done):
            def limp():
                with sim.lock:
                    sim.set_stiffness(motors, np.zeros(len(motors)))
                done()

            def hold():
                with sim.lock:
                    sim.pose_task(sim.crouch, REST_HOLD_S, limp)

            sim.pose_task(sim.crouch, REST_S, hold)

        return self._blocking("rest", start)

    def setStiffnesses(self, names, stiffnesses):
        def body():
            joints, motors = self._motors("setStiffnesses", names)
            self._sim.set_stiffness(motors, values("setStiffnesses", joints, stiffnesses))

        return self._do("setStiffnesses", body)

    def getStiffnesses(self, names):
        return self._do("getStiffnesses", lambda: self._sim.stiffness[self._motors("getStiffnesses", names)[1]])

    def setAngles(self, names, angles, fractionMaxSpeed):
        return self._set("setAngles", names, angles, fractionMaxSpeed, False)

    def changeAngles(self, names, changes, fractionMaxSpeed):
        return self._set("changeAngles", names, changes, fractionMaxSpeed, True)

    @qi.nobind
    def _set(self, method, names, angles, fraction, relative):
        def body():
            joints, motors = self._motors(method, names)
            speed = values(method, [""], fraction)[0]
            self._sim.set_angles(motors, values(method, joints, angles), speed, relative)

        return self._do(method, body)

    def angleInterpolation(self, names, angleLists, timeLists, isAbsolute):
        def start(done):
            joints, motors = self._motors("angleInterpolation", names)
            angles = _lists("angleInterpolation", joints, angleLists)
            times = _lists("angleInterpolation", joints, timeLists)
            for joint, a, t in zip(joints, angles, times):
                if len(a) != len(t) or not (np.all(np.diff(t) > 0) and t[0] > 0):
                    raise NaoqiError(f"ALMotion::angleInterpolation: {joint}: times must be increasing, "
                                     f"> 0 and one per angle")
            self._sim.interpolate(motors, angles, times, bool(isAbsolute), done)

        return self._blocking("angleInterpolation", start)

    def getAngles(self, names, useSensors):
        return self._do("getAngles", lambda: self._sim.angles(self._motors("getAngles", names)[1], bool(useSensors)))

    def getRobotPosition(self, useSensors):
        return self._do("getRobotPosition", self._sim.position)

    def getBodyNames(self, name):
        return self._do("getBodyNames", lambda: self._names.get("getBodyNames", name))

    def robotIsFallen(self):
        return self._do("robotIsFallen", lambda: self._sim.fallen_now)

    # ---- the walk engine (`naoqi.walk`): ALMotion's move calls
    @qi.nobind
    def _walk(self, method: str):
        if self._sim.walk is None:
            raise NaoqiError(f"ALMotion::{method}: this naoqi-sim has no walk engine (start it with --engine RESULT)")
        return self._sim.walk

    def move(self, x, y, theta):
        return self._do("move", lambda: self._walk("move").move(x, y, theta))

    def moveToward(self, x, y, theta):
        return self._do("moveToward", lambda: self._walk("moveToward").moveToward(x, y, theta))

    def moveTo(self, x, y, theta):
        promise = qi.Promise()
        failed = self._do("moveTo", lambda: self._walk("moveTo").moveTo(
            x, y, theta, lambda: promise.setValue(None), promise.setError))
        return promise.future() if failed is None else failed

    def moveIsActive(self):
        return self._do("moveIsActive", lambda: self._sim.walk is not None and self._sim.walk.moveIsActive())

    def stopMove(self):
        return self._do("stopMove", lambda: self._sim.walk is not None and self._sim.walk.stopMove())

    def getRobotVelocity(self):
        return self._do("getRobotVelocity", lambda: self._walk("getRobotVelocity").getRobotVelocity())


def _lists(method: str, joints: list[str], given: Any) -> list[np.ndarray]:
    """angleLists / timeLists: per joint a list of numbers (one joint: a number or a list)."""
    if len(joints) == 1 and not (isinstance(given, (list, tuple)) and given and isinstance(given[0], (list, tuple))):
        given = [given]
    if isinstance(given, (int, float)):
        given = [given] * len(joints)
    if not isinstance(given, (list, tuple)) or len(given) != len(joints):
        raise NaoqiError(f"ALMotion::{method}: {len(joints)} joints but the lists are {given!r}")
    rows = [row if isinstance(row, (list, tuple)) else [row] for row in given]
    return [values(method, list(row), list(row)) for row in rows]


@qi.multiThreaded()
class ALMemory(_Service):
    hidden: frozenset[str] = frozenset()

    def getData(self, key):
        return self._do("ALMemory.getData", lambda: self._value("getData", key))

    def getListData(self, keys):
        return self._do("ALMemory.getListData", lambda: [self._value("getListData", k) for k in keys])

    @qi.nobind
    def _value(self, method: str, key: Any) -> Any:
        sim = self._sim
        if key == FALL_KEY:
            return sim.fallen_now
        if key == CALLS_KEY:
            return [c for c in self._calls if not c.startswith("ALMemory.")]
        if key == TIMING_KEY:
            return sim.timing()
        index = sim.sensors.index.get(key) if isinstance(key, str) and key not in self.hidden else None
        if index is None:
            raise NaoqiError(f"ALMemory::{method}: unknown key {key}")
        return float(sim.values[index])


def listen_cause(text: str) -> str:
    """The cause in qi's listen error, on one line: its last line without the endpoint and boost's
    source location ("...endpoints:\nfailed to listen on H:P: bind: Address already in use [system:98 at ...]")."""
    last = " ".join(text.strip().splitlines()[-1:]) or text
    last = re.sub(r"\s*\[system:.*\]\s*$", "", last)
    return re.sub(r"^failed to listen on \S+: ", "", last).strip() or " ".join(text.split())


def serve(robot: RobotModel, url: str, seconds: float | None, on_ready: Callable[[str], None],
          hidden: tuple[str, ...] = (), video: Path | None = None, engine: Any = None) -> dict[str, Any]:
    """Serve the simulated Nao at `url` until SIGINT/SIGTERM (or `seconds`); the run's figures.

    With `video`, the physics thread keeps a qpos at the video's frame rate (a copy, nothing
    more, so the real-time clock does not notice) and the film is rendered after the serving.
    """
    check_url(url)
    sim = SimNao(robot)
    if engine is not None:  # a walk engine (`control.walk.WalkEngine`, one row) behind ALMotion's move calls
        sim.walk = WalkSession(engine, sim.position)
    if video is not None:
        sim.film, sim.film_every = [], frame_stride(sim.period)
    quiet()
    session = qi.Session()
    try:
        session.listenStandalone(url)
    except RuntimeError as error:
        raise UsageError(f"cannot listen on {url}: {listen_cause(str(error))}") from None
    calls: list[str] = []
    names = BodyNames(robot)
    session.registerService("ALMotion", ALMotion(sim, names, calls))
    memory = ALMemory(sim, names, calls)
    memory.hidden = frozenset(hidden)
    session.registerService("ALMemory", memory)
    stop = threading.Event()
    physics = threading.Thread(target=sim.run, args=(stop, seconds), name="physics", daemon=True)
    previous = {sg: signal.signal(sg, lambda *_: stop.set()) for sg in (signal.SIGINT, signal.SIGTERM)}
    try:
        physics.start()
        on_ready(session.endpoints()[0])
        while physics.is_alive() and not stop.wait(0.1):
            pass
    finally:
        stop.set()
        physics.join()
        session.close()
        for sg, handler in previous.items():
            signal.signal(sg, handler)
    summary = {"url": url, "seconds": round(sim.time_s, 3), **sim.timing(), "fell": sim.fell,
               "motion_calls": len([c for c in calls if not c.startswith("ALMemory.")])}
    if video is not None:
        count = save_video(frames(robot, sim.film), video, VIDEO_FPS, total=len(sim.film))
        summary.update(video=str(video), video_frames=count)
    return summary
