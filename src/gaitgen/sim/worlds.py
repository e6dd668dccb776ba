"""Worlds off the nominal floor: scaled friction, masses and servo gains, control delay, bumps,
slopes and pushes; each a `World` (data) that makes its own model.

- **Friction** scales every geom's sliding friction (a contact takes the larger of its pair's).
- **Mass** scales every link's mass and inertia; **servo gain** each position servo's kp.
- **Delay**: the servos get each command `delay_ticks` control ticks late, the stand pose held
  before (a FIFO at the physics, so it works for open and closed loops alike).
- **Bumps**: static boxes with the floor's friction and contact bits (`BumpField`: seeded, a strip ahead or
  a disc around the start).
- **Slope**: gravity tilted by the angle, the floor's plane kept: exact for a plane (a tilted
  floor's frame is this world); only what refers to the true vertical sees it: the torso angles a
  closed loop reads (from the floor's normal here, from gravity on a robot) and the fall rule.
- **Push**: at `time_s` after the settle the torso's free joint gets an instant change of linear
  velocity of impulse / total mass (the whole tree moves with it: exactly that impulse); a chunk
  boundary is put on that tick.
- **Start**: the stand pose's joint angles perturbed (`sim.state.Start`); **warm start**: the
  solver's warm start kept from step to step (`RolloutPhysics(keep_warm=True)`), not cleared at chunks.

A batch of candidates runs in them through `sim.in_worlds.simulate`.
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass

import mujoco
import numpy as np

from gaitgen.control.timeline import EpisodeConfig
from gaitgen.gaits.schema import BUMP_FIELDS
from gaitgen.robots import RobotModel
from gaitgen.robots.biped import FLOOR_CONTACT
from gaitgen.sensing.state import touch_model
from gaitgen.sim.state import Start


@dataclass(frozen=True)
class Box:
    """A static box on the floor: centre (x, y), half sizes, full height, yaw (rad)."""

    x: float
    y: float
    half_x: float
    half_y: float
    height: float
    yaw: float = 0.0


STRIP_DENSITY = 60 / (3.0 * 0.6)  # boxes per square metre of a drawn world's field: 60 on the default strip
AROUND_RADIUS_M = 1.5  # a drawn field around the start: most of where 16 s of random commands go


@dataclass(frozen=True)
class BumpField:
    """`count` random boxes, sides 1-4 cm, heights uniform in [max/2, max], random yaw. A `strip`
    `length_m` x `width_m` that starts `start_m` ahead of the origin along `direction_rad` (a gait
    that walks one way); or `around` the start, a disc of radius `length_m` clear within `start_m`
    (a walk engine, commanded any way, meets bumps wherever it goes)."""

    count: int
    max_height_m: float
    length_m: float = 3.0
    width_m: float = 0.6
    start_m: float = 0.2
    direction_rad: float = 0.0
    seed: int = 0
    shape: str = "strip"

    def __post_init__(self) -> None:
        if self.shape not in BUMP_FIELDS:
            raise ValueError(f"bump field shape {self.shape!r}: one of {', '.join(BUMP_FIELDS)}")

    @property
    def area_m2(self) -> float:
        if self.shape == "around":
            return float(np.pi * (self.length_m**2 - self.start_m**2))
        return self.length_m * self.width_m

    def boxes(self) -> tuple[Box, ...]:
        rng, n = np.random.default_rng(self.seed), self.count
        if self.shape == "around":  # uniform over the annulus' area
            radius = np.sqrt(rng.uniform(self.start_m**2, self.length_m**2, n))
            bearing = rng.uniform(0.0, 2 * np.pi, n)
            along, across = radius * np.cos(bearing), radius * np.sin(bearing)
        else:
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
    bump_field: str = "strip"  # or "around" the start (AROUND_RADIUS_M)
    bump_count: int | None = None  # None: STRIP_DENSITY over the field's area (60 on the strip)
    slope_deg: tuple[float, float] = (0.0, 3.0)
    push_Ns: tuple[float, float] = (0.0, 2.0)
    push_time_s: tuple[float, float] = (1.0, 9.0)  # after the settle: within the episode

    def ramped(self, share: float) -> Ranges:
        """These ranges `share` (0..1) of the way from the nominal world to themselves: a curriculum's
        worlds early in a run (every range's ends moved toward the nominal value, so 0 is the nominal
        world drawn every time, 1 these ranges; delays rounded to whole ticks)."""
        if not 0.0 <= share <= 1.0:
            raise ValueError(f"share must be in [0, 1], got {share}")
        if share == 1.0:
            return self
        moved = {key: tuple(nominal + share * (end - nominal) for end in getattr(self, key))
                 for key, nominal in NOMINAL.items()}
        moved["delay_ticks"] = tuple(int(round(end)) for end in moved["delay_ticks"])
        return dataclasses.replace(self, **moved)


NOMINAL = {"friction": 1.0, "mass": 1.0, "servo_gain": 1.0, "delay_ticks": 0, "bump_height_m": 0.0, "slope_deg": 0.0,
           "push_Ns": 0.0}  # each drawn range's value in the nominal world (`World()`)


def draw(rng: np.random.Generator, ranges: Ranges, k: int, direction_rad: float = 0.0) -> tuple[World, ...]:
    """The nominal world and k - 1 random ones, every number from `rng` in a fixed order (same
    seed, same worlds). Strips of bumps lie along `direction_rad` (the gait's target)."""
    worlds = [World()]
    for _ in range(k - 1):
        friction, mass, gain = (rng.uniform(*r) for r in (ranges.friction, ranges.mass, ranges.servo_gain))
        delay = int(rng.integers(ranges.delay_ticks[0], ranges.delay_ticks[1] + 1))
        height, seed = rng.uniform(*ranges.bump_height_m), int(rng.integers(2**31))
        slope, uphill = rng.uniform(*ranges.slope_deg), rng.uniform(0.0, 2 * np.pi)
        push = Push(float(rng.uniform(*ranges.push_time_s)), float(rng.uniform(*ranges.push_Ns)),
                    float(rng.uniform(0.0, 2 * np.pi)))
        bumps = _field(ranges, float(height), direction_rad, seed) if height else ()
        worlds.append(World(float(friction), float(mass), float(gain), delay, bumps, float(slope), float(uphill), push))
    return tuple(worlds)


def _field(ranges: Ranges, height: float, direction_rad: float, seed: int) -> BumpField:
    """A drawn world's bump field: the strip along the target, or the disc around the start."""
    field = BumpField(0, height, direction_rad=direction_rad, seed=seed, shape=ranges.bump_field)
    if ranges.bump_field == "around":
        field = dataclasses.replace(field, length_m=AROUND_RADIUS_M)
    count = ranges.bump_count if ranges.bump_count is not None else int(round(STRIP_DENSITY * field.area_m2))
    return dataclasses.replace(field, count=count)


def push_step(robot: RobotModel, world: World, config: EpisodeConfig) -> int:
    """The physics step at which the world's push acts (-1: none), on a control tick after the settle."""
    if world.push is None:
        return -1
    period = robot.biped.physics.control_period
    return (config.settle_ticks(robot) + round(world.push.time_s / period)) * robot.control_substeps
