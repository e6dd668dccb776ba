"""An evolved gait as a league agent: the result's `Controller` driven from the server's perceptions.

The league's server is the second test bed for an MJCF robot: its own MuJoCo build (3.5.0), its
own scene (the soccer field, the file's own contacts and options) and its agent protocol, with a
20 ms cycle and one cycle of sensor-to-motor latency. The agent joins, is beamed to its start,
holds gaitgen's stand pose with gaitgen's servo gains for `HOLD_S` (the beam drops the robot with
every joint at 0), then runs the result's controller from tick 0: two 10 ms controller ticks a
20 ms cycle, the second tick's targets sent as `(joint q 0 kp kd 0)`. The distance walked is the
server's own torso position, planar, from the end of the controller's settle to `seconds` later:
what `replay_distance` measures in gaitgen's own simulation.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from gaitgen.errors import UsageError
from gaitgen.playback.replay import replay
from gaitgen.rcss.agent import CYCLE_S, drive
from gaitgen.rcss.game import place
from gaitgen.rcss.link import RcssLink
from gaitgen.rcss.perception import Perception
from gaitgen.results import Result
from gaitgen.sensing.keys import inertial_key, joint_key
from gaitgen.sensing.sensors import torso_angles

HOLD_S = 2.0  # s the stand pose is held after the beam, before the gait starts
START = (-6.0, 0.0)  # m, world: in the left team's half, facing the right goal (+x)


@dataclass(frozen=True)
class AgentRun:
    distance_m: float  # the server's torso position, planar, from the gait's start to its end
    fell: bool
    fell_at_s: float | None
    seconds: float
    cycles: int
    start_xyz: tuple[float, float, float]
    end_xyz: tuple[float, float, float]


def league_robot(result: Result) -> str:
    """The server's name for the result's robot: its MJCF file's model name (T1, K1)."""
    biped = result.robot.biped
    if not biped.mjcf:
        raise UsageError(f"result {result.name} is for {biped.name}, which the league's server does not run "
                         f"(its robots: the MJCF robots of the rcsssmj package, t1 and k1)")
    if biped.flipped:
        raise UsageError(f"result {result.name}: robot {biped.name} reverses joints ({', '.join(biped.flipped)}), "
                         f"which the league's server counts the file's way")
    return mujoco.MjSpec.from_file(biped.mjcf).modelname


def play(result: Result, link: RcssLink, seconds: float) -> AgentRun:
    """Join, stand, and walk the result's gait for `seconds` in the server; what the server saw."""
    robot = result.robot
    names = robot.joint_names
    kp = {n: robot.biped.servo_of(n).kp for n in names}
    kd = {n: robot.biped.servo_of(n).damping for n in names}
    stand = dict(zip(names, robot.stand_ctrl))
    link.init(league_robot(result), "gaitgen", 1, robot_file=Path(robot.biped.mjcf))  # the file gaitgen evolved on
    place(link, *START, 0.0, hold={n: (stand[n], 0.0, kp[n], kd[n], 0.0) for n in names})
    drive(link, lambda _: stand, HOLD_S, kp, kd)
    controller = result.controller(robot, result.episode(seconds))
    reader = _Readings(controller.keys, robot.biped.hinges)
    ticks = int(round(CYCLE_S / robot.biped.physics.control_period))
    state = {"tick": 0}

    def step(perception: Perception) -> dict[str, float]:
        readings = reader(perception)
        for _ in range(ticks):
            command = controller(state["tick"], readings)
            state["tick"] += 1
        return dict(zip(names, (float(v) for v in command[0])))

    if result.settle_s > 0:  # the controller's own settle: the CPG fades in from the stand pose
        drive(link, step, result.settle_s, kp, kd)
    episode = drive(link, step, seconds, kp, kd)
    return AgentRun(episode.distance_m, episode.fell, episode.fell_at, float(episode.times[-1]), episode.cycles,
                    tuple(map(float, episode.start)), tuple(map(float, episode.end)))


def replay_distance(result: Result, seconds: float) -> tuple[float, bool]:
    """gaitgen's replay of the same seconds: the torso's planar displacement after the settle, and a fall."""
    metrics, traj = replay(result, seconds, keep_qpos=True)
    qpos = traj.qpos[0]
    finite = qpos[np.isfinite(qpos).all(axis=1)]
    start, end = finite[min(traj.settle_steps, len(finite) - 1)], finite[-1]
    return float(np.hypot(*(end[:2] - start[:2]))), bool(metrics.fell[0])


class _Readings:
    """The controller's readings from a perception: joint angles, torso angles, gyro, accelerometer.
    The server sends no foot pressure, so a gait that reads the FSRs cannot run there."""

    def __init__(self, keys: tuple[str, ...], hinges) -> None:
        self.keys = keys
        self._joints = {joint_key(j.name): j.name for j in hinges}
        known = set(self._joints) | {inertial_key(f"{kind}{a}") for kind in ("Angle", "Gyroscope", "Accelerometer")
                                     for a in "XYZ"}
        missing = [k for k in keys if k not in known]
        if missing:
            raise UsageError(f"the league's server does not send {missing[0]} (it sends joint angles, the torso's "
                             f"orientation, gyro and accelerometer): this gait cannot run there")

    def __call__(self, perception: Perception) -> np.ndarray | None:
        if not self.keys:
            return None
        values: dict[str, float] = {}
        for key, joint in self._joints.items():
            values[key] = perception.joints.get(joint, 0.0)
        if perception.torso_quat is not None:
            for axis, angle in zip("XYZ", torso_angles(np.asarray(perception.torso_quat))):
                values[inertial_key(f"Angle{axis}")] = float(angle)
        for kind, vector in (("Gyroscope", perception.gyro), ("Accelerometer", perception.accelerometer)):
            for axis, value in zip("XYZ", vector or (0.0, 0.0, 0.0)):
                values[inertial_key(f"{kind}{axis}")] = float(value)
        return np.array([[values[k] for k in self.keys]])
