"""Walking on command: one CPG that never restarts, steered between gaits by morphing its parameters.

    driver = Driver(robot, {"forward": Block.of(...), "left": Block.of(...)})   # drive.run.blocks(results)
    driver.command("forward")
    for tick in ...:
        servo = driver(tick, None)     # (1, nu), one 10 ms control tick: a `Controller`
    driver.command("left")             # via the stand pose, outputs continuous
    driver.command("stop")             # every swing gated out, the stand pose

The union network is one `LimitCycle` (population 1), one oscillator per joint that any command's
gait uses. A command is a parameter set over the union (`Params`): tau, amplitude (energy =
amplitude^2), offset, the coupling matrices a and b, and an output gate per joint, 1 on the
command's own joints and 0 on the others; the raw target is offset + gate x state. The command's
own joints get exactly its result's CPG (tau, energies, offsets, a, b; nothing couples into them
from the others), so once a switch is over the gait runs on its shipped result's limit cycle. The
oscillators it does not use run on hidden (gate 0, offset the stand pose) with their own gait's
swing and couplings among themselves: their phases stay alive and locked, and a gait fades in as
target = stand + g (its CPG - stand), g rising 0 -> 1, the settle blend every replay starts with.

A switch morphs every parameter, p(t) = p_from + s(t) (p_to - p_from), s a smoothstep, from the
values of the tick it comes in (possibly mid-morph): over MORPH_S, or, when gates close, over
STOP_S: the swing gated out while the posture goes to the stand pose, together. That is `stop`
(it keeps tau, swings and couplings running hidden). Measured on the shipped walks (forward at
full speed and @0.35, left, right, turn-left@0.6, turn-right@0.5, forward-feedback), each stopped
at 4 times: together over 1 s, 1 of the 28 stops fell (forward-feedback's); over 2 s, forward@0.35
fell; the posture first (1.5 s, legs stepping) and then the swing out (1 s), 4 of the full-speed
forward walk's 4 fell. A change from one gait to another is a stop, then the new gait's
fade-in (MORPH_S). A speed change within a gait is one MORPH_S morph.

Servo commands go through `CommandShaper` (clip to the joint ranges, slew at max speed per tick,
the stand pose for joints outside the union), as every other command path's do. The driver holds
no simulation state, so `gaitgen drive` streams its commands into the engine and a robot link can
send them one a tick.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np

from gaitgen.control.blocks import Block, Params, SpeedMap
from gaitgen.control.shaping import CommandShaper
from gaitgen.cpg import LimitCycle
from gaitgen.errors import UsageError
from gaitgen.robots import RobotModel
from gaitgen.sensing.state import columns

STOP = "stop"
MORPH_S = 1.0  # s: a switch
STOP_S = 1.0  # s: a switch that closes gates (a stop): the swing out and the posture to the stand pose
FLOOR_AMPLITUDE = 0.02  # rad: the least swing of a scaled gait, enough to keep a phase defined
KNOBS = ("amplitude", "posture")
"""What a speed's scale k < 1 turns down: the command's swings (amplitudes x k), or its posture (each
offset k of the way from the stand pose to the gait's: a forward walk leans less and slows down)."""
FOLLOW_RATE = 1e3  # 1/s: the oscillator's own smoothing of energy, made instant so the morph is the path


class Driver:
    """One robot's CPG on command, a `Controller` (one row): `command()` switches, each call gives a
    control tick's servo commands. It reads the readings its closed-loop commands' reflexes take
    (`keys`; none: open loop), each reflex weighted by its command's gate."""

    rows = 1

    def __init__(self, robot: RobotModel, commands: Mapping[str, Block],
                 speeds: Mapping[str, SpeedMap] | None = None) -> None:
        if not commands or STOP in commands:
            raise ValueError(f"commands: one or more gaits by name, not {STOP!r}")
        self.robot, self.speeds = robot, dict(speeds or {})
        self.dt = robot.biped.physics.control_period
        resolve = robot.biped.resolve  # gaits may name a joint by role or by name: the robot's own names from here on
        self._blocks = {name: dataclasses.replace(block, joints=tuple(map(resolve, block.joints)))
                        for name, block in commands.items()}
        self.keys = tuple(dict.fromkeys(key for block in self._blocks.values() for key in block.keys))
        joints: list[str] = []
        for block in self._blocks.values():
            joints += [j for j in block.joints if j not in joints]
        self.joints = tuple(joints)
        self.joint_ids = robot.joint_ids(self.joints)
        self._index = {joint: k for k, joint in enumerate(self.joints)}
        self._stand = robot.stand_ctrl[self.joint_ids]
        phase, self._hidden = np.zeros(len(joints)), np.zeros(len(joints))
        for block in reversed(self._blocks.values()):  # each joint starts at its first gait's phase and swing
            phase[self._at(block)] = block.phase
            self._hidden[self._at(block)] = block.amplitude
        first = self.params(next(iter(self._blocks)))
        self._from = self._to = self._now = self._stopped(first)
        alpha = max(block.alpha for block in self._blocks.values())  # only how fast a state joins its cycle
        self._cpg = LimitCycle([first.tau], self._now.amplitude[None] ** 2, a=first.a[None], b=first.b[None],
                               alpha=alpha, phase=phase[None], param_rate=FOLLOW_RATE)
        self.shaper = CommandShaper(robot, self.joint_ids, 1, settle_s=0.0)  # it starts at the stand pose
        self.tick = 0
        self._switch = 0
        self._morph_s = MORPH_S
        self._gait: str | None = None  # the gait the parameters go to (None: stopping or stopped)
        self._pending: tuple[str, Params] | None = None  # the gait to go on to once a stop is over
        self.current: tuple[str, float | None] = (STOP, None)
        self._reflexes = [(self._at(b), columns(self.keys, b.keys), b.feedback) for b in self._blocks.values()
                          if b.feedback is not None]

    @property
    def names(self) -> tuple[str, ...]:
        """The commands this driver knows, `stop` included."""
        return (*self._blocks, STOP)

    def params(self, name: str, scale: float = 1.0, knob: str = "amplitude") -> Params:
        """Command `name`'s parameter set over the union; a `scale` k below 1 turns its `knob` (KNOBS)."""
        if knob not in KNOBS:
            raise ValueError(f"knob must be one of {', '.join(KNOBS)}, not {knob!r}")
        block = self._blocks[name]
        n = len(self.joints)
        own = self._at(block)
        amplitude, offset, gate = self._hidden.copy(), self._stand.copy(), np.zeros(n)
        swing, posture = (scale, 1.0) if knob == "amplitude" else (1.0, scale)
        amplitude[own] = np.maximum(swing * block.amplitude, FLOOR_AMPLITUDE)  # the floor: a phase to keep
        offset[own] = self._stand[own] + posture * (block.offset - self._stand[own])
        gate[own] = 1.0
        a, b = np.zeros((n, n)), np.zeros((n, n))
        taken = np.zeros((n, n), dtype=bool)
        taken[own, :] = taken[:, own] = True  # the command's rows and columns: its own weights, no others
        a[np.ix_(own, own)], b[np.ix_(own, own)] = block.a, block.b
        for other in self._blocks.values():  # hidden oscillators keep their gaits' couplings among themselves
            grid = np.ix_(self._at(other), self._at(other))
            free = ~taken[grid]
            a[grid], b[grid] = np.where(free, other.a, a[grid]), np.where(free, other.b, b[grid])
            taken[grid] = True
        return Params(block.tau, amplitude, offset, a, b, gate)

    def command(self, name: str, speed: float | None = None, *, scale: float | None = None,
                knob: str = "amplitude") -> None:
        """Switch to command `name` (a gait or `stop`), at `speed` (m/s, through its SpeedMap) or at
        `scale` of `knob`; the morph starts from the parameters of this tick."""
        if name not in self.names:
            raise UsageError(f"unknown command {name!r} (known: {', '.join(self.names)})")
        if name == STOP:
            if speed is not None or scale is not None:
                raise UsageError(f"{STOP} takes no speed")
            target = self._stopped(self._to)
        else:
            if speed is not None:
                if name not in self.speeds:
                    raise UsageError(f"{name} takes no speed here (speeds: {', '.join(self.speeds) or 'none'})")
                scale, knob = self.speeds[name].scale(speed), self.speeds[name].knob
            target = self.params(name, 1.0 if scale is None else scale, knob)
        self._pending = None
        if name != STOP and self._gait not in (None, name):  # another gait walks: stop it first
            self._pending, target, name_to = (name, target), self._stopped(self._to), None
        else:
            name_to = None if name == STOP else name
        self._from, self._to, self._switch, self._gait = self._now, target, self.tick, name_to
        self._morph_s = MORPH_S
        self.current = (name, speed)
        if name_to is not None and not self._now.gate.any():  # from a standstill
            self._realign(name_to)

    def _realign(self, name: str) -> None:
        """Put gait `name`'s oscillators in the phase relations its result starts from (rotated so
        that its first oscillator keeps its running phase; each at its present radius).

        A gait fades in from a standstill, with every gate 0, so this moves no output; its own tau,
        swings and couplings take over at once and it fades in over its result's settle, so that it
        starts exactly as every episode it was evolved in did (a phase apart). It matters:
        the union's oscillators ran on under other gaits' couplings, and a network of coupled limit
        cycles can lock in more than one pattern; from where they happened to be, the shipped
        turn-right settled into one that falls, where from its own start it turns for 30 s.
        """
        block, target = self._blocks[name], self._to
        # hidden, the gait's own tau, swings and couplings take over at once: only posture and gates fade
        self._from = self._now = Params(target.tau, target.amplitude, self._now.offset, target.a, target.b,
                                        self._now.gate)
        self._cpg.set_params(tau=[target.tau], energy=target.amplitude[None] ** 2, a=target.a[None], b=target.b[None])
        own = self._at(block)
        x, v = self._cpg.state()
        phase = block.phase + (self._cpg.phases()[0, own[0]] - block.phase[0])
        radius = target.amplitude[own]
        x[0, own], v[0, own] = radius * np.sin(phase), radius * np.cos(phase)
        self._cpg.set_state(x, v)
        self._morph_s = block.settle_s

    def targets(self) -> np.ndarray:
        """This tick's raw CPG targets of the union's joints, (n,), before clip and slew."""
        return self._now.offset + self._now.gate * self._cpg.targets()[0]

    def __call__(self, tick: int, readings: np.ndarray | None = None) -> np.ndarray:
        """The servo commands (1, nu) of the next tick (`tick` counts along; the driver keeps its own),
        with its reflexes on `readings` (1, keys); without readings, the open-loop part."""
        pull, offset = self._feedback(readings) if readings is not None and self._reflexes else (None, None)
        return self.step(pull, offset)[None]

    def _feedback(self, readings: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each closed-loop command's contact pull (on its own oscillators) and reflex offsets, times its gate."""
        pull, offset = np.zeros((1, len(self.joints))), np.zeros((1, self.robot.model.nu))
        for own, wanted, reflex in self._reflexes:
            gate = float(self._now.gate[own].mean())
            s, extra = reflex(readings[:, wanted], _Part(self._cpg, own))
            if s is not None:
                pull[:, own] += gate * s
            if extra is not None:
                offset += gate * extra
        return pull, offset

    def stop(self) -> float:
        """`stop`: the posture to the stand pose, then the swing out; how long that takes (s)."""
        self.command(STOP)
        return STOP_S

    def step(self, pull: np.ndarray | None = None, offset: np.ndarray | None = None) -> np.ndarray:
        """The servo command vector (nu,) of this tick (plus reflex `offset`); then the CPG advances one
        tick (with input `pull`)."""
        if self._now is self._to and self._pending is not None:  # stopped for a change of gait: go on
            (self._gait, self._to), self._pending = self._pending, None
            self._switch = self.tick
            self._realign(self._gait)
        if self._now is not self._to:
            self._now = self._morphed((self.tick - self._switch) * self.dt)
            now = self._now
            self._cpg.set_params(tau=[now.tau], energy=now.amplitude[None] ** 2, a=now.a[None], b=now.b[None])
        command = self.shaper(self.tick, self.targets()[None], offset)[0]
        self._cpg.step(self.dt, pull)
        self.tick += 1
        return command

    def _stopped(self, params: Params) -> Params:
        """`stop` after `params`: every gate 0 and the stand pose; tau, swings and couplings run on hidden."""
        return Params(params.tau, params.amplitude, self._stand.copy(), params.a, params.b, np.zeros(len(self.joints)))

    def _morphed(self, elapsed: float) -> Params:
        """The parameters `elapsed` seconds into the switch, all of them together: over MORPH_S, or
        STOP_S if gates close."""
        before, after = self._from, self._to
        span = STOP_S if (after.gate < before.gate).any() else self._morph_s
        if elapsed >= span:
            return after
        s = float(_ease(elapsed / span))
        return before.toward(after, s, np.full_like(after.gate, s))

    def _at(self, block: Block) -> np.ndarray:
        return np.array([self._index[j] for j in block.joints], dtype=int)


class _Part:
    """Some oscillators of the union as a CPG of their own (what a command's reflex reads of it)."""

    def __init__(self, cpg: LimitCycle, own: np.ndarray) -> None:
        self._cpg, self._own = cpg, own

    def phases(self) -> np.ndarray:
        return self._cpg.phases()[:, self._own]

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        x, v = self._cpg.state()
        return x[:, self._own], v[:, self._own]


def _ease(u):
    """smoothstep, vectorised: 0 -> 1 over u in [0, 1] with zero slope at both ends."""
    u = np.clip(u, 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)
