"""A policy's actions as a `Controller`: joint targets, or modulations of an evolved CPG.

Both action spaces end in `CommandShaper`, the shaping every path uses (the stand pose blended
out over the settle, the joint ranges, the servo's slew limit), so a policy and an evolved gait
are commanded by the same code:

- `JointTargets` ("joints"): the gait's joints' position targets, the stand pose + 0.5 rad x
  the action (legged_gym's and MuJoCo Playground's "default pose + scaled action"): a zero action
  stands, so a policy starts from a robot on its feet;
- `CpgModulation` ("cpg"): a result's own `GaitController` (its CPG and, for a closed-loop gait,
  its reflexes), the policy scaling the CPG's frequency (one tau a network: it keeps the legs
  locked), each oscillator's amplitude and shifting each offset, CPG-RL style, through the CPG's
  own `set_params`: the limit cycle follows an amplitude or offset change along its smooth path,
  a frequency change at once, so the output never jumps. A zero action sets nothing: the
  evolved walk, exactly.

A vector environment restarts single robots while the others walk on, so rows keep their own
tick (`ticks`, shared with the environment): `RowShaper` blends each row in over its own settle,
and `restart_rows` sets a row back to its start by copying it from a twin built the same way and
never run. That works because every per-robot state in gaitgen's controllers is a numpy array
with the robots (the population) first.
"""

from __future__ import annotations

import copy

import numpy as np

from gaitgen.control.gait import GaitController
from gaitgen.control.shaping import CommandShaper
from gaitgen.control.timeline import blend_weight
from gaitgen.cpg import LimitCycle
from gaitgen.robots import RobotModel

FREQUENCY_SCALE = 0.5  # action -1..1: the CPG's frequency x (1 - 0.5 .. 1 + 0.5)
AMPLITUDE_SCALE = 0.5  # action -1..1: each oscillator's amplitude x (1 - 0.5 .. 1 + 0.5)
OFFSET_RAD = 0.2  # action -1..1: each oscillator's offset shifted by -0.2 .. +0.2 rad
JOINT_SCALE_RAD = 0.5  # action -1..1: each joint's target the stand pose's -0.5 .. +0.5 rad (then its range), by default
_AFTER_SETTLE = 2**40  # a tick long past any settle: CommandShaper's own blend weight is exactly 1 there
_STATE_PACKAGES = ("gaitgen.control", "gaitgen.cpg", "gaitgen.envs")


def restart_rows(live: object, twin: object, rows: np.ndarray, count: int, _seen: set[int] | None = None) -> None:
    """Rows `rows` of every per-row array (first axis `count`) of `live`, and of the controller
    objects it holds, copied from `twin`: an object built the same way that has not run."""
    seen = set() if _seen is None else _seen
    if id(live) in seen:
        return
    seen.add(id(live))
    for name, value in vars(live).items():
        other = getattr(twin, name, None)
        if isinstance(value, np.ndarray):
            if (isinstance(other, np.ndarray) and other is not value and value.ndim and value.shape[0] == count
                    and other.shape == value.shape and value.flags.writeable):
                value[rows] = other[rows]
        elif other is not None and type(value).__module__.startswith(_STATE_PACKAGES):
            restart_rows(value, other, rows, count, seen)


class RowShaper:
    """`CommandShaper` with a tick a row: each row blends in from the stand pose over its own settle.

    The row's blend weight goes in as the shaper's `fade` (a column, one a row) at a tick past the
    settle, where its own weight is exactly 1: the same arithmetic, number for number, as one
    shaper at that row's tick.
    """

    def __init__(self, shaper: CommandShaper, ticks: np.ndarray) -> None:
        self.shaper, self.ticks = shaper, ticks
        dt, settle = shaper.robot.biped.physics.control_period, shaper.settle_s
        last = int(np.ceil(settle / dt)) + 1  # from this tick on the weight is 1
        self._weights = np.array([blend_weight(t * dt, settle) for t in range(last + 1)])  # each tick's, once

    def __call__(self, tick: int, cpg: np.ndarray, offset: np.ndarray | None = None, fade: float = 1.0) -> np.ndarray:
        weight = self._weights[np.minimum(self.ticks, self._weights.size - 1)][:, None]
        return self.shaper(_AFTER_SETTLE, cpg, offset, fade * weight)  # type: ignore[arg-type]


class JointTargets:
    """The "joints" action space: a position target a gait joint, the stand pose + `scale_rad` x the
    action, shaped (the shaper keeps it in the joint's range). A crouched gait needs more than the
    default's 0.5 rad: the shipped walk engine bends its knees 0.62 rad past the stand pose."""

    keys: tuple[str, ...] = ()

    def __init__(self, robot: RobotModel, joint_ids: np.ndarray, rows: int, settle_s: float, ticks: np.ndarray,
                 scale_rad: float) -> None:
        self.rows, self.size, self.scale_rad = rows, joint_ids.size, scale_rad
        self.shaper = RowShaper(CommandShaper(robot, joint_ids, rows, settle_s), ticks)
        self._stand = robot.stand_ctrl[joint_ids]
        self.targets = np.tile(self._stand, (rows, 1))

    def act(self, actions: np.ndarray) -> None:
        self.targets = self._stand + self.scale_rad * np.minimum(np.maximum(actions, -1.0), 1.0)  # a clip

    def observed(self) -> np.ndarray:
        return np.empty((self.rows, 0))

    def __call__(self, tick: int, readings: np.ndarray | None) -> np.ndarray:
        return self.shaper(tick, self.targets)

    def stop(self) -> float:
        return 0.0


class ModulatedCPG:
    """A CPG whose rows at tick 0 do not step: a row that restarted sends its CPG's first targets,
    as a fresh `GaitController` does before its first step (the step is undone for those rows)."""

    def __init__(self, cpg: LimitCycle, ticks: np.ndarray) -> None:
        self.cpg, self.ticks = cpg, ticks

    def __getattr__(self, name: str):
        if name == "cpg":  # not set yet (a copy being built): no recursion
            raise AttributeError(name)
        return getattr(self.cpg, name)

    def step(self, dt: float, feedback: np.ndarray | None = None) -> None:
        fresh = np.flatnonzero(self.ticks == 0)
        before = copy.deepcopy(self.cpg) if fresh.size else None
        self.cpg.step(dt, feedback)
        if before is not None:
            restart_rows(self.cpg, before, fresh, self.cpg.shape[0])

    def targets(self) -> np.ndarray:
        return self.cpg.targets()

    def phases(self) -> np.ndarray:
        return self.cpg.phases()

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        return self.cpg.state()


class CpgModulation:
    """The "cpg" action space around a result's controller: [frequency, amplitude a joint, offset a
    joint] in [-1, 1], 0 the evolved gait. Observed: the CPG's state (x, v) an oscillator."""

    def __init__(self, controller: GaitController, ticks: np.ndarray) -> None:
        cpg = controller.cpg
        if not isinstance(cpg, LimitCycle):
            raise ValueError("the cpg action space modulates a limit-cycle CPG (no [sprint] schedule)")
        self.controller, self.rows, self.keys = controller, controller.rows, controller.keys
        self.oscillators = cpg.shape[1]
        self.size = 1 + 2 * self.oscillators
        x, v = cpg.state()  # on the cycle at the start: x^2 + v^2 is the energy, targets - x the offset
        self._tau, self._energy, self._offset = cpg.tau, x * x + v * v, cpg.targets() - x
        self._set = np.zeros((self.rows, self.size))  # the modulation the CPG runs with now
        controller.cpg = ModulatedCPG(cpg, ticks)  # type: ignore[assignment]
        controller.shaper = RowShaper(controller.shaper, ticks)  # type: ignore[assignment]

    def act(self, actions: np.ndarray) -> None:
        actions = np.clip(actions, -1.0, 1.0)
        changed = (actions != self._set).any(axis=1)
        if not changed.any():  # nothing new (a zero action from the start): the CPG is left alone
            return
        self._set = actions.copy()
        n = self.oscillators
        amplitude = 1.0 + AMPLITUDE_SCALE * actions[:, 1 : 1 + n]
        self.controller.cpg.set_params(tau=self._tau / (1.0 + FREQUENCY_SCALE * actions[:, 0]),
                                       energy=self._energy * amplitude**2,
                                       offset=self._offset + OFFSET_RAD * actions[:, 1 + n :])

    def observed(self) -> np.ndarray:
        x, v = self.controller.cpg.state()
        return np.concatenate([x, v], axis=1)

    def __call__(self, tick: int, readings: np.ndarray | None) -> np.ndarray:
        return self.controller(tick, readings)

    def stop(self) -> float:
        return self.controller.stop()
