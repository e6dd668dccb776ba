"""Worlds off the nominal floor: scaled friction, masses and servo gains, control delay, bumps,
slopes and pushes, and a batch of candidates run in them through the one chunk loop.

- **Friction** scales every geom's sliding friction (a contact takes the larger of its pair's).
- **Mass** scales every link's mass and inertia; **servo gain** each position servo's kp.
- **Delay**: the servos get each command `delay_ticks` control ticks late, the stand pose held
  before (a FIFO at the physics, so it works for open and closed loops alike).
- **Bumps**: static boxes with the floor's friction and contact bits (`BumpField`: seeded, a strip).
- **Slope**: gravity tilted by the angle, the floor's plane kept: exact for a plane (a tilted
  floor's frame is this world); only what refers to the true vertical sees it: the torso angles a
  closed loop reads (from the floor's normal here, from gravity on a robot) and the fall rule.
- **Push**: at `time_s` after the settle the torso's free joint gets an instant change of linear
  velocity of impulse / total mass (the whole tree moves with it: exactly that impulse); a chunk
  boundary is put on that tick.
- **Start**: the stand pose's joint angles perturbed (`sim.state.Start`); **warm start**: the
  solver's warm start kept from step to step (`RolloutPhysics(keep_warm=True)`), not cleared at chunks.

`simulate(robot, worlds, config, task, commands=... | controllers=...)`: one episode per world, one
`Trajectories` row each. Worlds are grouped by model structure (bump count) and push tick, a group
one rollout batch (a list of models where they differ): a world's numbers do not depend on the
others in the call, and the nominal world gives a plain replay's numbers bit for bit (a test).
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Callable, Sequence
from concurrent.futures import Future
from dataclasses import dataclass

import mujoco
import numpy as np

from gaitgen.control.base import Controller
from gaitgen.control.timeline import EpisodeConfig
from gaitgen.robots import RobotModel
from gaitgen.robots.biped import FLOOR_CONTACT
from gaitgen.sensing.state import StateSensors, touch_model
from gaitgen.sim.closed_loop import CHECK_TICKS, ClosedLoop
from gaitgen.sim.engine import new_trajectories
from gaitgen.sim.runner import OpenLoop, RolloutPhysics, run_chunks
from gaitgen.sim.state import Start, initial_states
from gaitgen.sim.task import Task
from gaitgen.sim.trajectories import Recorder, Trajectories


@dataclass(frozen=True)
class Box:
    """A static box on the floor: centre (x, y), half sizes, full height, yaw (rad)."""

    x: float
    y: float
    half_x: float
    half_y: float
    height: float
    yaw: float = 0.0


@dataclass(frozen=True)
class BumpField:
    """`count` random boxes in a strip `length_m` x `width_m` that starts `start_m` ahead of the
    origin along `direction_rad`: sides 1-4 cm, heights uniform in [max/2, max], random yaw."""

    count: int
    max_height_m: float
    length_m: float = 3.0
    width_m: float = 0.6
    start_m: float = 0.2
    direction_rad: float = 0.0
    seed: int = 0

    def boxes(self) -> tuple[Box, ...]:
        rng, n = np.random.default_rng(self.seed), self.count
        along = self.start_m + rng.uniform(0.0, self.length_m, n)
        across = rng.uniform(-0.5 * self.width_m, 0.5 * self.width_m, n)
        half = rng.uniform(0.005, 0.02, (n, 2))
        height = self.max_height_m * rng.uniform(0.5, 1.0, n)
        yaw = rng.uniform(0.0, np.pi, n)
        c, s = np.cos(self.direction_rad), np.sin(self.direction_rad)
        return tuple(Box(float(a * c - b * s), float(a * s + b * c), float(hx), float(hy), float(h), float(w))
                     for a, b, (hx, hy), h, w in zip(along, across, half, height, yaw))


@dataclass(frozen=True)
class Push:
    """An impulse on the torso, `time_s` after the settle, pointing along `direction_rad` (floor frame)."""

    time_s: float
    impulse_Ns: float
    direction_rad: float


@dataclass(frozen=True)
class World:
    """One world; the defaults are the nominal one (the floor every gait was evolved on)."""

    friction_scale: float = 1.0
    mass_scale: float = 1.0
    servo_gain_scale: float = 1.0
    delay_ticks: int = 0
    bumps: tuple[Box, ...] | BumpField = ()
    slope_deg: float = 0.0
    slope_direction_rad: float = 0.0  # the direction the floor rises in
    push: Push | None = None
    start: Start | None = None
    warm_start: bool = False

    def boxes(self) -> tuple[Box, ...]:
        return self.bumps.boxes() if isinstance(self.bumps, BumpField) else tuple(self.bumps)

    def physical(self) -> World:
        """This world without what does not change the model (push, delay, start): the key of its model."""
        return dataclasses.replace(self, push=None, delay_ticks=0, start=None, warm_start=False)

    def gravity(self, g: float) -> np.ndarray:
        """Gravity in the floor frame on a slope rising `slope_deg` along `slope_direction_rad`."""
        tilt, heading = np.radians(self.slope_deg), self.slope_direction_rad
        return -g * np.array([np.sin(tilt) * np.cos(heading), np.sin(tilt) * np.sin(heading), np.cos(tilt)])

    def model(self, robot: RobotModel, sensors: bool = False, keep: tuple[int, ...] | None = None) -> mujoco.MjModel:
        """A model of this world: sensors off as `robot.blind_model` (open loop), or only the sole
        touch sensors on as `closed_loop.touch_model` (`sensors=True`, for closed-loop gaits), or
        the sensors of the types in `keep` (a Gymnasium environment adds the accelerometer)."""
        keep = tuple(keep) if keep is not None else ((mujoco.mjtSensor.mjSENS_TOUCH,) if sensors else ())
        boxes = self.boxes()
        if not boxes and not keep:
            model = copy.deepcopy(robot.blind_model)
        elif not boxes and keep == (mujoco.mjtSensor.mjSENS_TOUCH,):
            model = touch_model(robot)
        else:
            spec = robot.spec.copy()
            friction = robot.biped.physics.floor_friction
            for k, box in enumerate(boxes):
                quat = [np.cos(box.yaw / 2), 0.0, 0.0, np.sin(box.yaw / 2)]
                spec.worldbody.add_geom(
                    name=f"bump{k}", type=mujoco.mjtGeom.mjGEOM_BOX, size=[box.half_x, box.half_y, box.height / 2],
                    pos=[box.x, box.y, box.height / 2], quat=quat, friction=friction, condim=3,
                    contype=FLOOR_CONTACT[0], conaffinity=FLOOR_CONTACT[1], rgba=[0.55, 0.45, 0.3, 1])
            for sensor in list(spec.sensors):
                if sensor.type not in keep:
                    spec.delete(sensor)
            model = spec.compile()
        if self.friction_scale != 1.0:
            model.geom_friction[:, 0] *= self.friction_scale
        if self.mass_scale != 1.0:
            model.body_mass[:] *= self.mass_scale
            model.body_inertia[:] *= self.mass_scale
        if self.servo_gain_scale != 1.0:
            model.actuator_gainprm[:, 0] *= self.servo_gain_scale
            model.actuator_biasprm[:, 1] *= self.servo_gain_scale
        if self.slope_deg != 0.0:  # (0, 0, -g) is left as it is: the nominal model stays bit for bit
            model.opt.gravity[:] = self.gravity(float(-robot.model.opt.gravity[2]))
        return model


@dataclass(frozen=True)
class Ranges:
    """What random worlds are drawn from (issue 10's ranges); each is (low, high)."""

    friction: tuple[float, float] = (0.6, 1.4)
    mass: tuple[float, float] = (0.85, 1.15)
    servo_gain: tuple[float, float] = (0.7, 1.3)
    delay_ticks: tuple[int, int] = (0, 2)  # 0-20 ms at the Nao's 10 ms tick
    bump_height_m: tuple[float, float] = (0.0, 0.015)
    bump_count: int = 60
    slope_deg: tuple[float, float] = (0.0, 3.0)
    push_Ns: tuple[float, float] = (0.0, 2.0)
    push_time_s: tuple[float, float] = (1.0, 9.0)  # after the settle: within the episode


def draw(rng: np.random.Generator, ranges: Ranges, k: int, direction_rad: float = 0.0) -> tuple[World, ...]:
    """The nominal world and k - 1 random ones, every number from `rng` in a fixed order (same
    seed, same worlds). Bump fields lie along `direction_rad` (the gait's target)."""
    worlds = [World()]
    for _ in range(k - 1):
        friction, mass, gain = (rng.uniform(*r) for r in (ranges.friction, ranges.mass, ranges.servo_gain))
        delay = int(rng.integers(ranges.delay_ticks[0], ranges.delay_ticks[1] + 1))
        height, seed = rng.uniform(*ranges.bump_height_m), int(rng.integers(2**31))
        slope, uphill = rng.uniform(*ranges.slope_deg), rng.uniform(0.0, 2 * np.pi)
        push = Push(float(rng.uniform(*ranges.push_time_s)), float(rng.uniform(*ranges.push_Ns)),
                    float(rng.uniform(0.0, 2 * np.pi)))
        bumps = BumpField(ranges.bump_count, float(height), direction_rad=direction_rad, seed=seed) if height else ()
        worlds.append(World(float(friction), float(mass), float(gain), delay, bumps, float(slope), float(uphill), push))
    return tuple(worlds)


class WorldPhysics(RolloutPhysics):
    """Rows that each live in their own world of one model structure: a list of models, the
    pushes applied to the state a chunk starts from, the controls delayed."""

    def __init__(self, robot: RobotModel, models: list[mujoco.MjModel], worlds: Sequence[World],
                 push_steps: np.ndarray, workers: int, touch: bool, keep_warm: bool = False) -> None:
        # a closed loop (it reads the touch sensors) runs its one-tick chunks as `engine.closed_loop` does
        super().__init__(models[0], workers, sensors=touch, per_thread=touch, keep_warm=keep_warm)
        self.models, self._single = models, all(m is models[0] for m in models)
        self.push_steps, self._kick = push_steps, np.zeros((len(worlds), 3))
        for row, (world, model) in enumerate(zip(worlds, models)):
            if world.push is not None:
                dv = world.push.impulse_Ns / mujoco.mj_getTotalmass(model)
                self._kick[row, :2] = dv * np.cos(world.push.direction_rad), dv * np.sin(world.push.direction_rad)
        self._qvel = 1 + robot.model.nq  # a free joint's first three velocities: linear, world frame
        self._delay = np.array([w.delay_ticks * robot.control_substeps for w in worlds])
        self._queue = {d: np.tile(robot.stand_ctrl, (len(worlds), d, 1)) for d in set(self._delay) if d > 0}

    def start(self, rows: np.ndarray, c0: int, state: np.ndarray, control: np.ndarray) -> Future:
        pushed = self.push_steps[rows] == c0
        if pushed.any():
            state = state.copy()
            state[pushed, self._qvel : self._qvel + 3] += self._kick[rows[pushed]]
        if self._queue:
            control = control.copy()
            for d, queue in self._queue.items():
                hit = self._delay[rows] == d
                full = np.concatenate([queue[rows[hit]], control[hit]], axis=1)
                control[hit], queue[rows[hit]] = full[:, : control.shape[1]], full[:, control.shape[1] :]
        return super().start(rows, c0, state, control)

    def model_for(self, rows: np.ndarray):
        return self.models[0] if self._single else [self.models[r] for r in rows]


def push_step(robot: RobotModel, world: World, config: EpisodeConfig) -> int:
    """The physics step at which the world's push acts (-1: none), on a control tick after the settle."""
    if world.push is None:
        return -1
    period = robot.biped.physics.control_period
    return (config.settle_ticks(robot) + round(world.push.time_s / period)) * robot.control_substeps


def simulate(robot: RobotModel, worlds: Sequence[World], config: EpisodeConfig, task: Task,
             commands: np.ndarray | None = None, controllers: Callable[[np.ndarray], Controller] | None = None,
             workers: int = 1,
             keep_qpos: bool = False) -> Trajectories:
    """One episode per world: open-loop `commands` ((ticks, nu) for all, or one row per world) or
    `controllers(rows)`, the controller of the robots in those worlds (rows index `worlds`; they say
    which candidate each world's robot is); one `Trajectories` row per world, in order."""
    if (commands is None) == (controllers is None):
        raise ValueError("give commands (open loop) or controllers (closed loop)")
    loop = controllers
    if commands is not None:
        commands = np.broadcast_to(commands, (len(worlds), *commands.shape[-2:]))
    models: dict[World, mujoco.MjModel] = {}
    steps = np.array([push_step(robot, world, config) for world in worlds])
    # rows that run as one batch: models of one structure and, in open loop, one push step (a push
    # is a chunk boundary, which starts the solver cold; every tick of a closed loop is one anyway)
    groups: dict[tuple[int, int, bool], list[int]] = {}
    for row, world in enumerate(worlds):
        if (key := world.physical()) not in models:
            models[key] = world.model(robot, sensors=loop is not None)
        groups.setdefault((models[key].ngeom, int(steps[row]) if loop is None else 0, world.warm_start), []).append(row)
    whole = new_trajectories(robot, len(worlds), config, keep_qpos)
    for (_, step, warm), rows in groups.items():
        part = new_trajectories(robot, len(rows), config, keep_qpos)
        physics = WorldPhysics(robot, [models[worlds[r].physical()] for r in rows], [worlds[r] for r in rows],
                               steps[rows], workers, touch=loop is not None, keep_warm=warm)
        try:
            state = initial_states(robot, len(rows), [worlds[r].start for r in rows])
            per_chunk = config.chunk_steps(robot) // robot.control_substeps
            source = (OpenLoop(_chunks(commands[rows], per_chunk, step // robot.control_substeps)) if loop is None
                      else _closed_source(robot, controllers(np.array(rows)), config, physics, state))
            recorder = Recorder(robot, task, part, 1 if loop is None else CHECK_TICKS)
            part.steps_simulated = run_chunks(physics, state, source, recorder, robot.control_substeps)
        finally:
            physics.close()
        _store(whole, part, np.array(rows))
    return whole


def _chunks(commands: np.ndarray, per_chunk: int, push_tick: int):
    """Whole-episode commands in chunks of `per_chunk` ticks, with one more boundary at the push tick."""
    edges = sorted(set(range(0, commands.shape[1], per_chunk)) | ({push_tick} & set(range(commands.shape[1]))))
    for t0, t1 in zip(edges, edges[1:] + [commands.shape[1]]):
        yield commands[:, t0:t1]


def _closed_source(robot: RobotModel, controller: Controller, config: EpisodeConfig, physics: WorldPhysics,
                   state: np.ndarray) -> ClosedLoop:
    """`engine.closed_loop`'s source on this group's physics: each row's first readings those of the
    reset pose in its own world (the FSRs weigh its masses on its slope)."""
    sensors = StateSensors(robot, physics.models[0])
    return ClosedLoop(robot, controller, config, sensors, physics.touch, sensors.at_rest(physics.models, state))


def _store(whole: Trajectories, part: Trajectories, rows: np.ndarray) -> None:
    for name in ("torso", "power", "fall_step", "qpos", "chunk_state", "chunk_step"):
        if getattr(whole, name) is not None:
            getattr(whole, name)[rows] = getattr(part, name)
    for row, failure in zip(rows, part.failure):
        whole.failure[row] = failure
    whole.steps_simulated += part.steps_simulated
