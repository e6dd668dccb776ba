"""An evolved CPG gait as a `Controller`, and the one place genes become one.

Each tick, in this order (the real robot's and every simulation's): the reflexes read the tick's
readings (a closed-loop gait's `[feedback]`: the contact pull as the CPG's input s, the balance
reflexes as command offsets), the CPG steps with that s (not before the first command), and the
command shaper blends it in from the stand pose, clips it to the joint ranges and slews it. An
open-loop gait reads nothing, so its commands can be made a chunk ahead of the physics.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from gaitgen.control.feedback import GaitFeedback
from gaitgen.control.shaping import CommandShaper, scheduled
from gaitgen.control.timeline import EpisodeConfig
from gaitgen.control.walk import WalkEngine
from gaitgen.cpg.base import Oscillator, smoothstep
from gaitgen.gaits import Gait, Genome
from gaitgen.robots import RobotModel
from gaitgen.sensing.keys import fsr_key, inertial_key

# A soft stop: the swing fades out over STOP_S while the posture goes back to the stand pose over
# STOP_POSTURE_S, each a smoothstep. A deploy rests (crouches) right after. The tests' walk stopped
# from 98 phases in naoqi-sim's physics (tests/test_stop.py, seeds 0-99): both together over 2 s,
# 16 stops fell forward as the fade ended (it kept its speed); the posture home over 0.75-1.5 s
# under a 2-2.5 s swing, 2; under a 1.5 s swing, up to 9; under a 3 s one, 46.
STOP_S = 2.0
STOP_POSTURE_S = 1.5


class GaitController:
    """A population's CPG gait (rows = the CPG's population), tick by tick."""

    def __init__(self, robot: RobotModel, joint_ids: np.ndarray, cpg: Oscillator, config: EpisodeConfig,
                 reflex: GaitFeedback | None = None, keys: tuple[str, ...] = ()) -> None:
        if (reflex is None) != (not keys):
            raise ValueError("a closed-loop gait names the readings its reflexes take; an open-loop one none")
        self.robot, self.joint_ids, self.reflex, self.keys = robot, joint_ids, reflex, tuple(keys)
        self.cpg = scheduled(cpg, config, robot)  # the episode's tau schedule, if any
        self.rows = cpg.shape[0]
        self.shaper = CommandShaper(robot, joint_ids, self.rows, config.settle_s)
        self._dt = robot.biped.physics.control_period
        self._stop_tick: np.ndarray | None = None  # each row's tick its soft stop begins (None: all walking)
        self._tick = 0

    def __call__(self, tick: int, readings: np.ndarray | None) -> np.ndarray:
        s, offset = (None, None) if self.reflex is None else self.reflex(readings, self.cpg)
        if tick > 0:
            self.cpg.step(self._dt, s)
        self._tick = tick
        if self._stop_tick is None:
            return self.shaper(tick, self.cpg.targets(), offset)
        elapsed = (tick - self._stop_tick)[:, None] * self._dt  # < 0: that row still walks
        swing, posture = (1.0 - smoothstep(elapsed / span) for span in (STOP_S, STOP_POSTURE_S))
        targets, about = self.cpg.targets(), self.cpg.offsets()
        stand = self.shaper.stand[self.joint_ids]
        return self.shaper(tick, stand + posture * (about - stand) + swing * (targets - about),
                           None if offset is None else swing * offset)

    def stop(self) -> float:
        """Begin the soft stop: the swing and the reflexes fade out over STOP_S, the posture goes
        home to the stand pose over STOP_POSTURE_S (smoothsteps: the output does not jump). With the
        swing faded out in the walking posture, a fast walk falls forward; with both together it
        keeps too much of its speed at the end."""
        self.stop_at(np.full(self.rows, self._tick + 1))
        return STOP_S

    def stop_at(self, ticks: np.ndarray) -> None:
        """Each row's soft stop begins at its own tick (a champion's stop check stops copies of one
        walk at several phases in one batch)."""
        self._stop_tick = np.asarray(ticks, dtype=int).reshape(self.rows)


def reading_keys(gait: Gait) -> tuple[str, ...]:
    """The readings a gait's feedback takes, by ALMemory name; () for an open-loop gait."""
    keys = [inertial_key(reflex.signal) for reflex in gait.reflexes]
    if gait.contact is not None:
        keys += [fsr_key("LFoot", "TotalWeight"), fsr_key("RFoot", "TotalWeight")]
    return tuple(dict.fromkeys(keys))


def gait_controller(robot: RobotModel, gait: Gait, genome: Genome, genes: np.ndarray,
                    config: EpisodeConfig) -> GaitController | WalkEngine:
    """The controller of unit genes (rows, n) of `gait`: each row's CPG and, for a gait with
    `[feedback]`, its reflexes built from the same genes; a gait with a [command] box is a walk engine."""
    params = genome.decode(np.atleast_2d(genes))
    joint_ids = robot.joint_ids(gait.joints)
    if gait.command is not None:
        keys = reading_keys(gait)
        reflex = GaitFeedback(gait, params, robot, keys) if keys else None
        return WalkEngine(robot, joint_ids, genome.build(params), gait.command, config, reflex, keys)
    if not gait.closed_loop:
        return GaitController(robot, joint_ids, genome.build(params), config)
    keys = reading_keys(gait)
    return GaitController(robot, joint_ids, genome.build(params), config, GaitFeedback(gait, params, robot, keys), keys)


def command_chunks(robot: RobotModel, controller, config: EpisodeConfig, start_tick: int = 0) -> Iterator[np.ndarray]:
    """An open-loop controller's servo commands chunk by chunk from `start_tick`, (rows, chunk ticks,
    nu) each, made when asked: the runner asks for chunk k + 1 while the physics of chunk k runs on
    its threads, so the CPG costs no wall time of its own. Ticks before `start_tick` are run but
    not yielded (a continued episode)."""
    if controller.keys:
        raise ValueError("a closed-loop controller's commands depend on its readings: they cannot be made ahead")
    ticks = config.ticks(robot)
    per_chunk = config.chunk_steps(robot) // robot.control_substeps
    for tick in range(start_tick):
        controller(tick, None)
    for t0 in range(start_tick, ticks, per_chunk):
        commands = np.empty((controller.rows, min(per_chunk, ticks - t0), robot.model.nu))
        for k in range(commands.shape[1]):
            commands[:, k] = controller(t0 + k, None)
        yield commands


def open_loop_commands(robot: RobotModel, joint_ids: np.ndarray, cpg: Oscillator, config: EpisodeConfig) -> np.ndarray:
    """Servo commands of every row of an open-loop CPG for every tick, (rows, ticks, nu)."""
    controller = GaitController(robot, joint_ids, cpg, config)
    return np.concatenate(list(command_chunks(robot, controller, config)), axis=1)
