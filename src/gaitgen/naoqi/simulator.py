"""One simulated Nao in real time: the physics thread of `gaitgen naoqi-sim`.

Like the Nao's DCM, a 10 ms control tick sets every motor's servo target, then two 5 ms physics
steps run; the tick k starts at wall time start + k x 10 ms (a tick that starts more than 5 ms
after that is counted late; the sim catches up, and re-anchors after a stall of over 0.2 s).
What ALMotion asks for becomes, per motor:
- `setAngles` / `changeAngles`: a goal and a speed (fraction x max speed); each tick the servo
  target moves toward the goal by at most speed x 10 ms;
- `angleInterpolation`: a timed piecewise-linear path from the current command (a `MotionTask`); a
  later command for the same joint takes that joint out of the task;
- every servo target is clipped to the joint's range and slewed at most max speed x 10 ms per
  tick (the robot's limits);
- stiffness s in [0, 1] scales the position servo's gain: force = s kp (target - q) on a
  private copy of the model (`actuator_gainprm[i, 0]`, `actuator_biasprm[i, 1]`). A limp
  joint's command follows its measured angle (so stiffening it again does not jerk it), and it
  gets LIMP_FRICTION_NM of friction loss instead of the powered servo's (an assumption, not a
  measured figure: an unpowered Nao joint is held by its gearbox; with the powered servo's
  0.03 N m the limp crouch of `rest` tips over here, with 0.2 it stays, and a limp arm still
  falls under gravity).
- a walk (`walk`, a `naoqi.walk.WalkSession`: ALMotion's move calls) drives every motor while it is
  active, from the readings of the tick before (its reflexes, as in simulation); a fall ends it.
Sensor values (gaitgen.sensing.keys, ALMemory's keys) and the fall flag are read after each tick.
All state is behind `lock`; callers (the qi services) hold it for each call.
"""

from __future__ import annotations

import copy
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from gaitgen.robots import RobotModel
from gaitgen.robots.model import STAND_KEY
from gaitgen.sensing.posture import fallen, heading
from gaitgen.sensing.sensors import Sensors

LATE_S = 0.005  # a tick that starts later than this after its time is late
RESYNC_S = 0.2  # behind by more than this: drop the lost time instead of racing to catch up

LIMP_FRICTION_NM = 0.2
# rest(): NAOqi's "Crouch"-like posture, knees fully bent, torso upright over the feet, arms down
CROUCH = {"LHipPitch": -0.9, "RHipPitch": -0.9, "LKneePitch": 2.1, "RKneePitch": 2.1,
          "LAnklePitch": -1.18, "RAnklePitch": -1.18}


@dataclass
class MotionTask:
    """A timed path for some motors (angleInterpolation, wakeUp, rest); done when all are."""

    start_s: float
    paths: dict[int, tuple[np.ndarray, np.ndarray]]  # motor -> (times from start, angles), starting at (0, now)
    on_done: Callable[[], None] | None = None
    cancelled: list[int] = field(default_factory=list)


class SimNao:
    def __init__(self, robot: RobotModel) -> None:
        self.robot = robot
        self.model = copy.deepcopy(robot.model)
        self.data = mujoco.MjData(self.model)
        mujoco.mj_resetDataKeyframe(self.model, self.data, self.model.key(STAND_KEY).id)
        mujoco.mj_forward(self.model, self.data)
        self.kp = self.model.actuator_gainprm[:, 0].copy()
        self.dofs = robot.qvel_index
        self.friction = self.model.dof_frictionloss[self.dofs].copy()
        self.sensors = Sensors(robot)
        nu = self.model.nu
        self.period = robot.biped.physics.control_period
        self.substeps = robot.control_substeps
        self.max_step = robot.max_speed * self.period
        self.ctrl = robot.stand_ctrl.copy()
        self.goal = self.ctrl.copy()
        self.speed = self.max_step.copy()
        self.stiffness = np.ones(nu)
        self.crouch = robot.stand_ctrl.copy()
        for joint, angle in CROUCH.items():
            self.crouch[robot.joint_names.index(joint)] = angle
        self.crouch = np.clip(self.crouch, robot.ctrl_low, robot.ctrl_high)
        self.tasks: list[MotionTask] = []
        self.lock = threading.Lock()
        self.ticks = self.late_ticks = self.resyncs = 0
        self.worst_lateness_s = self.worst_at_s = 0.0
        self.fell = False
        self.fallen_now = False
        self.film: list[np.ndarray] | None = None  # qpos every `film_every` ticks, for --video
        self.film_every = 1
        self.walk: Any = None  # a naoqi.walk.WalkSession, set by the services when there is a walk engine
        self.set_stiffness(np.arange(nu), np.ones(nu))
        self._read()

    # ---- what the services call (with `lock` held)
    @property
    def time_s(self) -> float:
        return self.ticks * self.period

    def set_stiffness(self, motors: np.ndarray, values: np.ndarray) -> None:
        values = np.clip(values, 0.0, 1.0)
        self.stiffness[motors] = values
        self.model.actuator_gainprm[motors, 0] = self.kp[motors] * values
        self.model.actuator_biasprm[motors, 1] = -self.kp[motors] * values
        dofs = self.dofs[motors]
        self.model.dof_frictionloss[dofs] = values * self.friction[motors] + (1.0 - values) * LIMP_FRICTION_NM

    def set_angles(self, motors: np.ndarray, angles: np.ndarray, fraction: float, relative: bool = False) -> None:
        self._release(motors)
        base = self.ctrl[motors] if relative else 0.0
        self.goal[motors] = np.clip(base + angles, self.robot.ctrl_low[motors], self.robot.ctrl_high[motors])
        self.speed[motors] = float(np.clip(fraction, 0.0, 1.0)) * self.max_step[motors]

    def interpolate(self, motors: np.ndarray, angle_lists: list[np.ndarray], time_lists: list[np.ndarray],
                    absolute: bool, on_done: Callable[[], None] | None = None) -> MotionTask:
        self._release(motors)
        paths = {}
        for motor, angles, times in zip(motors, angle_lists, time_lists):
            start = self.ctrl[motor]
            target = angles if absolute else start + np.cumsum(angles)
            target = np.clip(target, self.robot.ctrl_low[motor], self.robot.ctrl_high[motor])
            paths[int(motor)] = (np.concatenate([[0.0], times]), np.concatenate([[start], target]))
        task = MotionTask(self.time_s, paths, on_done)
        self.tasks.append(task)
        return task

    def pose_task(self, pose: np.ndarray, seconds: float, on_done: Callable[[], None] | None = None) -> MotionTask:
        motors = np.arange(self.model.nu)
        return self.interpolate(motors, [np.array([a]) for a in pose], [np.array([seconds])] * len(motors),
                                True, on_done)

    def angles(self, motors: np.ndarray, use_sensors: bool) -> np.ndarray:
        if use_sensors:
            return self.data.qpos[self.robot.qpos_index[motors]].copy()
        return self.ctrl[motors].copy()

    def position(self) -> list[float]:
        q = self.data.qpos
        return [float(q[0]), float(q[1]), float(heading(q[3:7]))]

    # ---- the physics thread
    def tick(self) -> list[Callable[[], None]]:
        """One control tick and its physics steps (lock held); returns the finished tasks' callbacks."""
        now = self.time_s + self.period  # the target this tick must reach
        wanted = self.goal.copy()
        ends = []
        free_speed = np.ones(self.model.nu, dtype=bool)
        for task in self.tasks:
            for motor, (times, angles) in list(task.paths.items()):
                wanted[motor] = np.interp(now - task.start_s, times, angles)
                free_speed[motor] = False
                if now - task.start_s >= times[-1] - 1e-9:
                    self.goal[motor] = angles[-1]
                    del task.paths[motor]
            if not task.paths:
                ends.append(task)
        finished: list[Callable[[], None]] = []
        if self.walk is not None and self.walk.active:
            keys = self.walk.keys
            readings = self.values[[self.sensors.index[k] for k in keys]][None] if keys else None
            wanted = self.walk(self.ticks, readings)[0]
            self.goal, free_speed[:] = wanted.copy(), False
        if self.walk is not None:
            finished, self.walk.finished = self.walk.finished, []
        step = np.where(free_speed, np.minimum(self.speed, self.max_step), self.max_step)
        self.ctrl = self.ctrl + np.clip(wanted - self.ctrl, -step, step)
        limp = self.stiffness <= 0.0
        if limp.any():
            measured = self.data.qpos[self.robot.qpos_index[limp]]
            self.ctrl[limp] = np.clip(measured, self.robot.ctrl_low[limp], self.robot.ctrl_high[limp])
            self.goal[limp] = self.ctrl[limp]
        self.data.ctrl[:] = self.ctrl
        for _ in range(self.substeps):
            mujoco.mj_step(self.model, self.data)
        self.ticks += 1
        if self.film is not None and self.ticks % self.film_every == 0:
            self.film.append(self.data.qpos.copy())
        self._read()
        if self.fallen_now and self.walk is not None and self.walk.active:
            self.walk.fell()
        self.tasks = [t for t in self.tasks if t not in ends]
        return [t.on_done for t in ends if t.on_done is not None] + finished

    def run(self, stop: threading.Event, seconds: float | None = None) -> None:
        """Tick in real time until `stop` is set (or `seconds` of sim time have run)."""
        start = time.perf_counter()
        k = 0
        while not stop.is_set() and (seconds is None or self.time_s < seconds - 1e-9):
            due = start + k * self.period
            now = time.perf_counter()
            if now < due:
                time.sleep(due - now)
                now = time.perf_counter()
            lateness = now - due
            if lateness > self.worst_lateness_s:
                self.worst_lateness_s, self.worst_at_s = lateness, self.time_s
            if lateness > LATE_S:
                self.late_ticks += 1
            if lateness > RESYNC_S:
                start += lateness
                self.resyncs += 1
            with self.lock:
                done = self.tick()
            for callback in done:
                callback()
            k += 1

    def timing(self) -> dict[str, float | int]:
        return {"ticks": self.ticks, "late_ticks": self.late_ticks,
                "worst_lateness_ms": round(self.worst_lateness_s * 1e3, 3),
                "worst_at_s": round(self.worst_at_s, 2), "resyncs": self.resyncs}

    # ---- internals
    def _release(self, motors: np.ndarray) -> None:
        """A new command for these motors ends their part of any running task."""
        for task in self.tasks:
            for motor in motors:
                if task.paths.pop(int(motor), None) is not None:
                    task.cancelled.append(int(motor))

    def _read(self) -> None:
        self.values = self.sensors.read(self.data)
        q = self.data.qpos
        self.fallen_now = bool(fallen(np.array(q[2]), q[3:7], self.robot.stand_height))
        self.fell = self.fell or self.fallen_now
