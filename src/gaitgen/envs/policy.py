"""A trained policy as a result: its file, and a `Controller` that replay, robustness and transfer drive.

A policy file (`policy.json`) is the environment's `Setup` the policy was trained on, the
stable-baselines3 model beside it (`policy.zip`, the file `model.save` writes) and how much it
cost (simulated steps, wall time). `read_policy` gives a `PolicyResult`, which answers what the
yardsticks ask of a `results.Result` (robot, gait, Task, episode, `controller`), so a PPO walk is
replayed, pushed, tilted and moved to PyBullet by the same code, in the same 227 cases, as an
evolved CPG.

`PolicyController` is the policy behind the `Controller` interface: each tick it builds the
observation the environment would (the readings under their keys, for "cpg" the CPG's state,
clipped alike), asks the policy for its deterministic action and drives the same action
controller (`envs.actions`). The closed loop reads no accelerometer (it needs another dynamics
pass), so only a policy trained with `accelerometer=False` runs outside the environment.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from gaitgen import __version__
from gaitgen.control.timeline import EpisodeConfig
from gaitgen.envs.batch import Setup, action_controller, bound, observation_keys, resolve
from gaitgen.errors import UsageError
from gaitgen.gaits import Gait
from gaitgen.gaits.command import command_at
from gaitgen.results import Result, checked_robot, file_name, gait_episode, versions
from gaitgen.robots import RobotModel, load, robot_names
from gaitgen.sensing.keys import sensor_keys
from gaitgen.sensing.state import columns
from gaitgen.sim.task import Task
from gaitgen.storage import atomic_write

POLICY_FORMAT = 1
ALGORITHMS = ("PPO", "SAC", "TD3", "A2C")  # stable-baselines3's continuous-action algorithms
Predict = Callable[[np.ndarray], np.ndarray]  # observations (rows, keys) -> actions (rows, size)


class PolicyController:
    """A policy as a `Controller` of `rows` robots started together (the closed loop's episodes)."""

    def __init__(self, setup: Setup, robot: RobotModel, gait: Gait, result: Result | None, config: EpisodeConfig,
                 rows: int, predict: Predict) -> None:
        self.rows, self.predict = rows, predict
        self._ticks = np.zeros(rows, dtype=int)
        # a walk engine's policy observes the command of each tick: the episode's schedule
        self._commands = config.commands if gait.command is not None else None
        self._period = robot.biped.physics.control_period
        self.inner = action_controller(robot, gait, result, config, rows, self._ticks, setup.joint_scale_rad)
        observed = sensor_keys(robot, accelerometer=False)
        self.keys = observed + tuple(k for k in self.inner.keys if k not in observed)
        self._observed, self._inner = columns(self.keys, observed), columns(self.keys, self.inner.keys)
        keys = observation_keys(setup, robot, gait)
        limits = np.array([bound(k) for k in keys])
        self._low, self._high = limits[:, 0], limits[:, 1]
        self.observation_size = len(keys)

    def observation(self, readings: np.ndarray, tick: int = 0) -> np.ndarray:
        parts = [readings[:, self._observed], self.inner.observed()]
        if self._commands is not None:
            parts.append(np.tile(command_at(self._commands, np.array([tick * self._period])), (self.rows, 1)))
        return np.clip(np.concatenate(parts, axis=1), self._low, self._high).astype(np.float32)

    def __call__(self, tick: int, readings: np.ndarray | None) -> np.ndarray:
        readings = np.asarray(readings, dtype=float)
        self._ticks[:] = tick
        self.inner.act(np.asarray(self.predict(self.observation(readings, tick)), dtype=float))
        return self.inner(tick, readings[:, self._inner] if self._inner.size else None)

    def stop(self) -> float:
        return self.inner.stop()


@dataclass(frozen=True)
class PolicyResult:
    """A policy file made usable: what the yardsticks ask of a `Result`, and the trained model."""

    path: Path
    data: dict[str, Any]
    setup: Setup
    robot: RobotModel
    gait: Gait
    base: Result | None  # the result a "cpg" policy modulates
    training: EpisodeConfig  # the timeline it was trained on (its settle is every run's)
    trained_task: Task  # the Task it was trained on, on its robot
    predict: Predict
    closed_loop = True  # it reads the sensors every tick
    kind = "policy"

    @property
    def name(self) -> str:
        return file_name(self.path, "policy")

    @property
    def settle_s(self) -> float:
        return self.training.settle_s

    def episode(self, seconds: float, command=None) -> EpisodeConfig:
        return gait_episode(self.gait, self.settle_s, seconds, command, f"policy {self.name}")

    @property
    def walk_command(self) -> tuple[float, float, float] | None:
        return None if self.gait.command is None else tuple(self.gait.command.default)

    def task(self, robot: RobotModel) -> Task:
        return self.trained_task if robot is self.robot else resolve(self.setup, robot)[3]

    def controller(self, robot: RobotModel, config: EpisodeConfig, rows: int = 1) -> PolicyController:
        return PolicyController(self.setup, robot, self.gait, self.base, config, rows, self.predict)


def write_policy(path: Path, model: Any, setup: Setup, robot: RobotModel, extra: dict[str, Any]) -> None:
    """`path` (policy.json) and the model beside it (same stem, .zip); the JSON last, so a file that
    exists names a complete model."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    zip_path = path.with_suffix(".zip")
    partial = zip_path.with_name(zip_path.stem + ".partial.zip")
    model.save(str(partial))
    partial.replace(zip_path)
    data = {"policy_format": POLICY_FORMAT, "gaitgen_version": __version__, "versions": versions(),
            "algorithm": type(model).__name__, "model": zip_path.name, "robot": robot.biped.name,
            **({"robot_digest": robot.biped.digest} if robot.biped.digest else {}),
            **({"robot_file": robot.key} if robot.key and robot.key not in robot_names() else {}),
            "setup": dataclasses.asdict(setup), **extra}
    atomic_write(path, (json.dumps(data, indent=2) + "\n").encode())


def read_policy(path: Path | str, robot: str | None = None) -> PolicyResult:
    """A policy file, checked (its robot as a result's, its setup, its model), ready to run."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as error:
        raise UsageError(f"policy file {path} cannot be read ({error})") from None
    if not isinstance(data, dict) or data.get("policy_format") != POLICY_FORMAT:
        raise UsageError(f"policy file {path} is not a gaitgen policy of format {POLICY_FORMAT}")
    model_robot = checked_robot(path, data, robot)
    try:
        setup = Setup(**data["setup"])
        gait, base, config, task = resolve(setup, model_robot)
    except (KeyError, TypeError, ValueError, UsageError) as error:
        raise UsageError(f"policy file {path}: bad setup ({error})") from None
    if load(setup.robot).biped.name != model_robot.biped.name:
        raise UsageError(f"policy file {path}: its setup is for robot {setup.robot}, the file names "
                         f"{model_robot.biped.name}")
    if setup.accelerometer:
        raise UsageError(f"policy file {path} observes the accelerometer, which replay, robustness and transfer "
                         "do not read: train it with accelerometer=False")
    algorithm, model_path = data.get("algorithm"), path.parent / str(data.get("model", ""))
    if algorithm not in ALGORITHMS:
        raise UsageError(f"policy file {path}: unknown algorithm {algorithm!r} (known: {', '.join(ALGORITHMS)})")
    if not model_path.is_file():
        raise UsageError(f"policy file {path}: its model {model_path} is missing")
    try:
        import stable_baselines3
    except ImportError:
        raise UsageError("a policy needs the rl extra: pip install 'gaitgen[rl]'") from None
    model = getattr(stable_baselines3, algorithm).load(str(model_path), device="cpu")
    probe = PolicyController(setup, model_robot, gait, base, config, 1, lambda obs: obs)
    sizes = (probe.observation_size, probe.inner.size)
    if (model.observation_space.shape, model.action_space.shape) != ((sizes[0],), (sizes[1],)):
        raise UsageError(f"policy file {path}: its model takes {model.observation_space.shape} observations and "
                         f"gives {model.action_space.shape} actions, its setup {sizes[0]} and {sizes[1]}")
    if base is not None:
        data = {**data, "parameters": {"tau": base.tau}}  # the CPG's period: where robustness pushes
    return PolicyResult(path, data, setup, model_robot, gait, base, config, task,
                        lambda obs: model.predict(obs, deterministic=True)[0])
