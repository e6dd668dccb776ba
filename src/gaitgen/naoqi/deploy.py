"""Run a result's gait on whatever answers at a NAOqi URL: a real Nao or naoqi-sim, one code path.

1. Before any motion call: the plan (`plan.check_stream` on the whole stream: every command in
   range and speed, none clipped; a closed-loop gait's open-loop part; a drive schedule's stream,
   `naoqi.schedule`); the robot's "Body" has every joint the run commands; ALMemory serves the
   torso angles the fall check reads, the feet's FSR totals and every key a closed-loop gait's
   feedback reads; the robot stands (torso within 20 deg of upright, 40 % of its mass on its feet),
   since wakeUp would stand a fallen robot up by force. A refusal is a UsageError (exit 2) and
   nothing has been sent to ALMotion but getBodyNames.
2. wakeUp, then the plan's first command (the gait's stand pose, all joints) over 2 s by
   angleInterpolation.
3. The job's `Controller` live, tick by tick at 10 ms of wall time (a result's is
   `Result.controller`, as in simulation): one ALMemory getListData of AngleX/AngleY and the keys
   the controller reads (a closed-loop gait's feedback: `control.feedback.GaitFeedback`, the contact
   pull as the CPG's input s, the reflexes' command offsets); `CommandShaper` shapes the command (an
   open-loop gait's are the plan's while nothing stops it); setAngles(the gait's joints and those
   its reflexes move, command, 1.0) without waiting (each command is within one tick's max-speed
   step of the last, so fraction 1.0 reaches it in a tick). A tick whose start is over 5 ms late
   is counted.
4. Stops: a fall (torso tilt from AngleX/AngleY past the fall rule's 50 deg) -> rest() at once
   (protective crouch, stiffness off: a fade would keep the legs swinging as it falls), stopped_by
   "fall", fell true (the CLI exits 1 after the summary); SIGINT/SIGTERM -> the controller's soft
   stop (a gait's: swing and posture back to the stand pose together over 2 s), then rest(),
   stopped_by "signal" (a second signal skips the rest of the fade); the end of --seconds: the
   same fade and rest, stopped_by "time". A hung or lost robot: `RobotLost` (exit 1).
distance_m is the torso's displacement along the gait's target direction (turned by the robot's
heading at the start), from getRobotPosition(True) when the CPG starts to when the stop begins.
"""

from __future__ import annotations

import signal
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from gaitgen.control.base import Controller
from gaitgen.errors import UsageError
from gaitgen.naoqi.link import QiLink, RobotLost, RobotRefused
from gaitgen.naoqi.plan import Plan, sent_joints
from gaitgen.robots import RobotModel
from gaitgen.sensing.keys import fsr_key, inertial_key
from gaitgen.sensing.posture import FALL_TILT_RAD, tilt_of_angles
from gaitgen.sensing.state import columns

STAND_S = 2.0
WAKE_WAIT_S, REST_WAIT_S = 10.0, 10.0  # what wakeUp / rest may take on top of the call timeout
LATE_S = 0.005
ANGLES = [inertial_key("AngleX"), inertial_key("AngleY")]
FEET = [fsr_key("LFoot", "TotalWeight"), fsr_key("RFoot", "TotalWeight")]  # the stand check's
UPRIGHT_TILT_RAD = np.deg2rad(20.0)  # naoqi-sim reads 10 deg standing (its stand pose leans), 1 crouched, 100+ fallen
ON_FEET_SHARE = 0.4  # of its mass on its feet: standing and crouched read all of it; lifted or sitting, little


@dataclass
class Job:
    """What a deploy runs: a `Controller` (one row), the joints it sends, how many ticks, the pose it
    starts from and the direction its distance is measured along."""

    name: str
    robot: RobotModel
    controller: Controller
    joints: list[str]
    ticks: int
    stand: np.ndarray
    direction: np.ndarray
    closed_loop: bool = False

    @property
    def dt(self) -> float:
        return self.robot.biped.physics.control_period

    @property
    def keys(self) -> list[str]:
        """What each tick reads from ALMemory: the torso angles (the fall check), then the controller's other keys."""
        return ANGLES + [key for key in self.controller.keys if key not in ANGLES]


def gait_job(plan: Plan) -> Job:
    """A result's plan as a deploy: its controller (`Result.controller`), live from the plan's first tick."""
    gait = plan.result.gait
    return Job(gait.name, plan.robot, plan.result.controller(plan.robot, plan.config), list(sent_joints(gait, plan.robot)),
               len(plan.commands), plan.stand, gait.target_direction, gait.closed_loop)


def check_robot(link: QiLink, plan: Job) -> None:
    """The pre-motion checks that need the robot (no motion call but getBodyNames): its joints, the
    ALMemory keys the run reads, and that it stands (`check_standing`)."""
    try:
        body = link.call(link.motion, "getBodyNames", "Body")
    except RobotRefused as refused:
        raise UsageError(f"the robot at {link.url} refused a check: {refused}") from None
    missing = [j for j in plan.robot.joint_names if j not in body]
    if missing:
        raise UsageError(f"the robot at {link.url} has no joint(s) {', '.join(missing)}; refused")
    keys = list(dict.fromkeys([*plan.keys, *FEET]))
    readings: list[Any] = []
    try:
        readings = link.call(link.memory, "getListData", keys)
        unserved = [key for key, value in zip(keys, readings) if not isinstance(value, (int, float))]
    except RobotRefused as refused:
        unserved = [key for key in keys if not _served(link, key)]
        if not unserved:
            raise UsageError(f"the robot at {link.url} refused a check: {refused}") from None
    if unserved:
        raise UsageError(f"the robot at {link.url} does not serve the ALMemory key(s) {', '.join(unserved)}, "
                         f"which {_readers(plan, unserved)}; refused")
    check_standing(link.url, plan.robot, dict(zip(keys, readings)))


def _readers(plan: Job, keys: list[str]) -> str:
    """Who reads these keys, as the end of a sentence ("the fall check and the stand check read")."""
    who = [f"gait {plan.name}'s feedback"] if set(keys) & set(plan.keys[len(ANGLES):]) else []
    who += ["the fall check"] if set(keys) & set(ANGLES) else []
    who += ["the stand check"] if set(keys) & set(ANGLES + FEET) else []
    return " and ".join(who) + (" reads" if len(who) == 1 else " read")


def check_standing(url: str, robot: RobotModel, readings: dict[str, float]) -> None:
    """Refuse a robot that is not upright on its feet: wakeUp and the stand pose would stand a fallen
    (or sitting, or held up) robot up by force. One UsageError line."""
    why = posture_fault(readings[ANGLES[0]], readings[ANGLES[1]], sum(readings[k] for k in FEET),
                        mujoco.mj_getTotalmass(robot.model))
    if why is not None:
        raise UsageError(f"the robot at {url} is not upright on its feet: {why}; stand it on its feet first "
                         f"(wakeUp would force it up); refused")


def posture_fault(roll: float, pitch: float, feet_kg: float, mass_kg: float) -> str | None:
    """What is wrong with the posture read from the IMU's angles and the feet's FSRs (None: upright, on its feet)."""
    lean = tilt_of_angles(roll, pitch)
    if lean > UPRIGHT_TILT_RAD:
        return f"its torso is {np.rad2deg(lean):.0f} deg from upright (at most {np.rad2deg(UPRIGHT_TILT_RAD):.0f})"
    if feet_kg < ON_FEET_SHARE * mass_kg:
        return (f"its feet carry {feet_kg:.1f} kg of its {mass_kg:.1f} kg (at least {ON_FEET_SHARE:.0%}: "
                f"it is lying, sitting or held up)")
    return None


def _served(link: QiLink, key: str) -> bool:
    try:
        return isinstance(link.call(link.memory, "getData", key), (int, float))
    except RobotRefused:
        return False


class _Signals:
    """SIGINT/SIGTERM counted instead of raised, for the length of a `with`."""

    def __enter__(self) -> _Signals:
        self.count = 0
        self._old = {sg: signal.signal(sg, self._caught) for sg in (signal.SIGINT, signal.SIGTERM)}
        return self

    def _caught(self, *_: Any) -> None:
        self.count += 1

    def __exit__(self, *_: Any) -> None:
        for sg, handler in self._old.items():
            signal.signal(sg, handler)


def deploy(plan: Job, url: str, timeout: float,
           setup: Callable[[QiLink], Callable[[dict[str, Any] | None], None]] | None = None) -> dict[str, Any]:
    """Deploy a job (`gait_job` of a result's plan, `naoqi.schedule.schedule_job` of a drive schedule,
    the walk service's); `setup(link)` runs after the checks, before any motion (a service to register),
    and returns a teardown, called with the summary (None if the run broke off) before the link closes."""
    link = QiLink(url, timeout)
    teardown, summary = None, None
    try:
        check_robot(link, plan)
        if setup is not None:
            teardown = setup(link)
        with _Signals() as signals:
            summary = _run(link, plan, signals)
            return summary
    except RobotRefused as refused:
        raise RobotLost(f"the robot at {url} refused a call during the run: {refused}") from None
    finally:
        if teardown is not None:
            teardown(summary)
        link.close()


def _run(link: QiLink, plan: Job, signals: _Signals) -> dict[str, Any]:
    motion, robot = link.motion, plan.robot
    summary: dict[str, Any] = {"url": link.url, "gait": plan.name, "distance_m": 0.0, "seconds": 0.0,
                               "fell": False, "stopped_by": None, "ticks": 0, "late_ticks": 0,
                               "worst_lateness_ms": 0.0, "closed_loop": plan.closed_loop}
    link.call(motion, "wakeUp", extra_s=WAKE_WAIT_S)
    names = list(robot.joint_names)
    stand = [[float(a)] for a in plan.stand]
    if not signals.count:
        link.call(motion, "angleInterpolation", names, stand, [[STAND_S]] * len(names), True, extra_s=STAND_S)
    if signals.count:
        summary["stopped_by"] = "signal"
        link.call(motion, "rest", extra_s=REST_WAIT_S)
        return summary
    start = link.call(motion, "getRobotPosition", True)
    keys, joints = plan.keys, plan.joints
    wanted = columns(tuple(keys), plan.controller.keys)
    sent = robot.joint_ids(joints)
    dt, ticks = plan.dt, plan.ticks
    pending, fade_end, worst, late = None, None, 0.0, 0
    t0 = time.perf_counter()
    k = 0
    while True:
        due = t0 + k * dt
        now = time.perf_counter()
        if now < due:
            time.sleep(due - now)
            now = time.perf_counter()
        worst = max(worst, now - due)
        late += now - due > LATE_S
        if fade_end is None and (signals.count or k >= ticks):
            summary["stopped_by"] = "signal" if signals.count else "time"
            summary["distance_m"] = _distance(link, plan, start)
            summary["seconds"] = round(now - t0, 3)
            fade_end = k + int(round(plan.controller.stop() / dt))
        if fade_end is not None and (k >= fade_end or signals.count > 1):
            break
        readings = np.array(link.call(link.memory, "getListData", keys), dtype=float)
        if tilt_of_angles(readings[0], readings[1]) > FALL_TILT_RAD:
            summary.update(fell=True, stopped_by="fall", seconds=round(time.perf_counter() - t0, 3))
            summary["distance_m"] = _distance(link, plan, start)
            break
        command = plan.controller(k, readings[None, wanted] if wanted.size else None)[0][sent]
        if pending is not None:
            link.wait(pending, "setAngles")
        pending = link.send(motion, "setAngles", joints, [float(v) for v in command], 1.0)
        k += 1
    if pending is not None:
        link.wait(pending, "setAngles")
    summary.update(ticks=k, late_ticks=int(late), worst_lateness_ms=round(worst * 1e3, 3))
    link.call(motion, "rest", extra_s=REST_WAIT_S)
    summary["distance_after_stop_m"] = _distance(link, plan, start)
    return summary


def _distance(link: QiLink, plan: Job, start: list[float]) -> float:
    x, y, _ = link.call(link.motion, "getRobotPosition", True)
    theta = start[2]
    direction = plan.direction
    c, s = np.cos(theta), np.sin(theta)
    along = np.array([c * direction[0] - s * direction[1], s * direction[0] + c * direction[1]])
    return round(float(np.dot([x - start[0], y - start[1]], along)), 4)
