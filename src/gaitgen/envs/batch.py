"""The environment's core: N robots, each on its own episode, one control tick at a time.

`WalkEnv` is one row of it and `WalkVectorEnv` all of them. A tick is the closed loop's
(`sim.closed_loop.ClosedLoop`): the controller gets the readings of the state the last tick ended
in (the reset pose's before the first), its commands go to the physics, and the new state is read
with `sensing.state.StateSensors` (the closed loop's reader) plus MuJoCo's accelerometer. The
reward is the Task's fitness tick by tick (`envs.reward`); an episode ends at the Task's fall
rule, at failed physics, or after the settle and `episode_s` (truncated).
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from gaitgen.control.timeline import EpisodeConfig
from gaitgen.envs.actions import JOINT_SCALE_RAD, CpgModulation, JointTargets, restart_rows
from gaitgen.envs.physics import TickPhysics, observed_model
from gaitgen.envs.reward import EpisodeScore
from gaitgen.envs.tracking import TrackingScore
from gaitgen.gaits import Gait, load_gait
from gaitgen.results import Result, read_result, shipped_results
from gaitgen.robots import DEFAULT_ROBOT, RobotModel, load
from gaitgen.sensing.keys import sensor_keys
from gaitgen.sensing.state import StateSensors, as_slice, columns
from gaitgen.sim.evaluate import gait_worlds
from gaitgen.sim.state import Start, initial_states
from gaitgen.sim.task import Task
from gaitgen.sim.worlds import World, push_step

ACTIONS = ("joints", "cpg")
# generous bounds no walk reaches (readings are clipped to them): rad, kg, rad/s, m/s^2, the CPG's state
BOUNDS = {"Position": 2 * np.pi, "FSR": 1e4, "Angle": np.pi, "Gyroscope": 1e3, "Accelerometer": 1e5, "CPG": 10.0,
          "Command": 10.0}
COMMAND_KEYS = ("gaitgen/Command/VX", "gaitgen/Command/VY", "gaitgen/Command/Yaw")  # a walk engine's, m/s and rad/s


def bound(key: str) -> tuple[float, float]:
    """The (low, high) an observation under `key` is clipped to."""
    for word, limit in BOUNDS.items():
        if f"/{word}" in key:
            return (0.0 if word == "FSR" else -limit), limit
    raise KeyError(key)


@dataclasses.dataclass(frozen=True)
class Setup:
    """What an environment is: the robot, the gait (its joints, target and Task), the action space,
    the episode, the worlds, the result a "cpg" policy modulates, and the Task's weights."""

    robot: str = "nao-h25"
    gait: str = "frontal"
    action: str = "joints"
    episode_s: float = 10.0
    worlds: int = 1
    result: str | None = None  # "cpg": the result to modulate (default: the robot's shipped one of the gait); its gait
    settle_s: float | None = None  # default: the result's settle ("cpg"), else EpisodeConfig's 0.5 s
    start_noise_rad: float = 0.0  # every reset's hinge angles off by N(0, this), as training's starts
    heading_weight: float | None = None  # default: the gait's
    drift_weight: float | None = None  # default: the gait's
    accelerometer: bool = True  # observed; False: only what every closed loop reads (a policy replay and
    # robustness can run, `envs.policy`)
    joint_scale_rad: float = JOINT_SCALE_RAD  # "joints": an action of ±1 moves a target this far from the stand pose

    def check(self) -> None:
        if self.action not in ACTIONS:
            raise ValueError(f"action must be one of {', '.join(ACTIONS)}, got {self.action!r}")
        if self.worlds < 1 or not self.episode_s > 0 or self.start_noise_rad < 0 or not self.joint_scale_rad > 0:
            raise ValueError("worlds must be >= 1, episode_s > 0, start_noise_rad >= 0 and joint_scale_rad > 0")


def resolve(setup: Setup, robot: RobotModel) -> tuple[Gait, Result | None, EpisodeConfig, Task]:
    """What a setup runs on `robot`: the gait, the result a "cpg" policy modulates, the timeline and the Task."""
    setup.check()
    result = read_result(setup.result or shipped_name(setup.gait, robot), robot=setup.robot) \
        if setup.action == "cpg" else None
    gait = result.gait if result else load_gait(setup.gait, robot)
    if result and (gait.sprint or gait.command is not None):
        raise ValueError(f"gait {gait.name}: the cpg action space modulates a limit-cycle CPG; a [sprint] schedule's "
                         "or a walk engine's is another kind (use action='joints')")
    settle = setup.settle_s if setup.settle_s is not None else (result.settle_s if result else EpisodeConfig.settle_s)
    config = EpisodeConfig(episode_s=setup.episode_s, settle_s=settle)
    weights = {"heading_weight": setup.heading_weight, "drift_weight": setup.drift_weight}
    task = dataclasses.replace(Task.for_gait(robot, gait), **{k: v for k, v in weights.items() if v is not None})
    return gait, result, config, task


def shipped_name(gait: str, robot: RobotModel) -> str:
    """The shipped result a "cpg" setup modulates by default: the robot's own (`t1-frontal`), else the gait's."""
    own = f"{robot.biped.name}-{gait}"
    return own if robot.biped.name != DEFAULT_ROBOT and own in shipped_results() else gait


def observation_keys(setup: Setup, robot: RobotModel, gait: Gait) -> tuple[str, ...]:
    """What a setup observes: the robot's readings (`sensor_keys`), for "cpg" its CPG's state (x, v), and
    for a walk engine's task the command of the tick."""
    cpg = [f"gaitgen/CPG/{j}/{part}" for part in ("X", "V") for j in gait.joints] if setup.action == "cpg" else []
    command = COMMAND_KEYS if gait.command is not None else ()
    return sensor_keys(robot, accelerometer=setup.accelerometer) + tuple(cpg) + command


def action_controller(robot: RobotModel, gait: Gait, result: Result | None, config: EpisodeConfig, rows: int,
                      ticks: np.ndarray, joint_scale_rad: float) -> JointTargets | CpgModulation:
    """The controller a policy's actions drive: joint targets (`Setup.joint_scale_rad` for an action of
    ±1), or the modulated CPG of `result`."""
    if result is None:
        return JointTargets(robot, robot.joint_ids(gait.joints), rows, config.settle_s, ticks, joint_scale_rad)
    return CpgModulation(result.controller(robot, config, rows), ticks)


class WalkBatch:
    """`rows` robots of one `Setup`; `restart` puts rows at a start, `step` runs a tick of the live ones."""

    def __init__(self, setup: Setup, rows: int, threads: int = 1, cold_start_s: float | None = None) -> None:
        setup.check()
        self.setup, self.rows = setup, rows
        robot = self.robot = load(setup.robot)
        self.gait, self.result, self.config, self.task = resolve(setup, robot)
        self.ticks_per_episode = self.config.ticks(robot)
        self.ticks = np.zeros(rows, dtype=int)  # each row's tick in its episode (shared with the controller)
        self.controller, self._twin = self._controller(self.ticks), self._controller(np.zeros(rows, dtype=int))
        self.global_tick = 0  # the controller's tick: > 0 after the first call (its rows restart on their own)
        scorer = EpisodeScore if self.task.sigma is None else TrackingScore
        self.score = scorer(robot, self.task, self.config, rows)
        period, cold = robot.biped.physics.control_period, None
        if cold_start_s is not None:
            cold = max(1, round(cold_start_s / period)) * robot.control_substeps
        self.physics = TickPhysics(robot, rows, threads, python=True if cold is not None else None, cold_every=cold)
        model = observed_model(robot, World(), setup.accelerometer)
        self.sensors = StateSensors(robot, model)
        self._accel = as_slice(int(model.sensor("accelerometer").adr[0]) + np.arange(3) if setup.accelerometer else
                               np.arange(0))
        self._observed = as_slice(columns(self.sensors.keys, sensor_keys(robot, accelerometer=False)))
        self._wanted = columns(self.sensors.keys, self.controller.keys)
        self.observation_keys = observation_keys(setup, robot, self.gait)
        bounds = np.array([bound(k) for k in self.observation_keys])
        self.low, self.high = bounds[:, 0], bounds[:, 1]
        self.action_size = self.controller.size
        self.readings = np.zeros((rows, len(self.sensors.keys)))  # the next tick's readings, state_keys order
        self.commands = np.tile(robot.stand_ctrl, (rows, 1))  # the servo commands of the last tick
        self.worlds: tuple[World, ...] = (World(),)
        self._models: dict[World, mujoco.MjModel] = {World(): model}
        self.row_worlds = [World()] * rows
        self._stand = initial_states(robot, 1)[0]  # the stand keyframe's state, every start's
        self._at_rest: dict[int, np.ndarray] = {}  # a world's first readings from the exact keyframe

    def _controller(self, ticks: np.ndarray) -> JointTargets | CpgModulation:
        return action_controller(self.robot, self.gait, self.result, self.config, self.rows, ticks,
                                 self.setup.joint_scale_rad)

    def close(self) -> None:
        self.physics.close()

    def draw_worlds(self, rng: np.random.Generator) -> None:
        """The worlds episodes are drawn from: the nominal one and `worlds` - 1 from the gait's
        [worlds] ranges (or the defaults), as a run in randomised worlds draws a generation's."""
        if self.setup.worlds > 1:
            key = [int(rng.integers(2**31))]
            self.worlds = gait_worlds(self.gait, self.config.episode_s, self.setup.worlds, key)

    def _model(self, world: World) -> mujoco.MjModel:
        physical = world.physical()
        if physical not in self._models:
            self._models[physical] = observed_model(self.robot, physical, self.setup.accelerometer)
        return self._models[physical]

    def restart(self, rows: np.ndarray, rngs: list[np.random.Generator], schedule: tuple | None = None) -> np.ndarray:
        """Rows `rows` at the start of a new episode, each in a world drawn by its own generator (a walk
        engine's command schedule too, unless `schedule` is given): their first observations (rows, keys)."""
        restart_rows(self.controller, self._twin, rows, self.rows)
        self.ticks[rows] = 0
        self.score.restart(rows)
        robot, command = self.robot, self.gait.command
        for row, rng in zip(rows, rngs):
            if command is not None:  # its own schedule, drawn as a generation's is (drawn even when one is
                # given, so the generator's later draws, the world and start noise, are the same either way)
                drawn = command.schedule(self.config.settle_s + self.config.episode_s, rng)
                self.score.set_schedule(int(row), schedule if schedule is not None else drawn)
            world = self.worlds[int(rng.integers(len(self.worlds)))] if len(self.worlds) > 1 else self.worlds[0]
            if self.setup.start_noise_rad > 0:
                world = dataclasses.replace(world, start=Start(self.setup.start_noise_rad, (int(rng.integers(2**63)),)))
            self.row_worlds[row] = world
            model = self._model(world)
            state = self._stand if world.start is None else world.start.apply(robot, self._stand)
            kick = np.zeros(3)
            if world.push is not None:
                speed = world.push.impulse_Ns / mujoco.mj_getTotalmass(model)
                kick[:2] = speed * np.cos(world.push.direction_rad), speed * np.sin(world.push.direction_rad)
            tick = push_step(robot, world, self.config) // robot.control_substeps if world.push else -1
            self.physics.place(int(row), model, state, tick, kick, world.delay_ticks, world.start is None)
            self.readings[row] = self._first_readings(model, state, world.start is None)
        self.commands[rows] = robot.stand_ctrl
        return self.observe(rows)

    def _first_readings(self, model: mujoco.MjModel, state: np.ndarray, keyframe: bool) -> np.ndarray:
        """What a closed loop reads before its first tick (`StateSensors.at_rest`), kept for the keyframe."""
        if not keyframe:
            return self.sensors.at_rest([model], state[None])[0]
        if id(model) not in self._at_rest:
            self._at_rest[id(model)] = self.sensors.at_rest([model], state[None])[0]
        return self._at_rest[id(model)]

    def observe(self, rows: np.ndarray) -> np.ndarray:
        """The observations of rows (rows, keys), float32: `observation_keys`' values."""
        parts = [self.readings[rows][:, self._observed], self.physics.sensordata[rows][:, self._accel],
                 self.controller.observed()[rows]]
        if isinstance(self.score, TrackingScore):  # the command of each row's next tick
            tick = np.minimum(self.ticks[rows], self.score.commands.shape[1] - 1)
            parts.append(self.score.commands[rows, tick])
        return np.minimum(np.maximum(np.concatenate(parts, axis=1), self.low), self.high).astype(np.float32)  # a clip

    def step(self, actions: np.ndarray, live: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One tick: every row's action in, the live rows (a sorted index) simulated. Their
        observations (live, keys) and rewards (live,); `score.terminated` / `truncated` say which ended."""
        self.controller.act(np.asarray(actions, dtype=float).reshape(self.rows, self.action_size))
        readings = self.readings[:, self._wanted] if self._wanted.size else None
        self.commands = self.controller(self.global_tick, readings)
        self.global_tick += 1
        states = self.physics.step(live, self.commands[live], self.ticks[live])
        self.readings[live] = self.sensors.read(states[:, -1], self.physics.sensordata[live])
        reward = self.score.tick(live, states, self.ticks[live])
        self.ticks[live] += 1
        return self.observe(live), reward
