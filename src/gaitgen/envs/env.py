"""`WalkEnv`: one simulated robot as a Gymnasium environment.

    env = gymnasium.make("gaitgen/Walk-v0")              # or WalkEnv(robot="t1", gait="frontal", action="cpg")
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

Observation: `observation_keys`, the robot's readings under gaitgen's (ALMemory's) keys
(`sensing.keys.sensor_keys`: joint angles, FSR cells and totals, torso angles, gyroscope,
accelerometer), read as the closed loop reads them, and for "cpg" the CPG's state (x, v). Action:
"joints", a position target a gait joint in [-1, 1] over its range; "cpg", the frequency, each
oscillator's amplitude and offset around a result's CPG (`envs.actions`). Reward: the gait's Task
fitness tick by tick (`envs.reward`): an episode's rewards add up to `Task.score`'s fitness.
Termination: the Task's fall rule (or failed physics); truncation: after the settle and
`episode_s`. The environment is deterministic; the seed draws the worlds (`worlds` > 1: the
nominal one and K - 1 random ones, one an episode) and the start noise. A walk engine's task (the
`walk` gait) draws each episode's command schedule too, observes the tick's command and pays its
tracking fitness (`envs.tracking`); `reset(options={"commands": schedule})` gives one instead.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from gaitgen.envs.actions import JOINT_SCALE_RAD
from gaitgen.envs.batch import Setup, WalkBatch

_ONE = np.array([0])


class WalkEnv(gym.Env):
    """One robot walking its gait's Task; `Setup`'s fields are the arguments (and `cold_start_s`:
    the solver's warm start kept this long, None: one tick as the vector env, 1.0 as the open-loop
    engine, for an open-loop result's replay bit for bit)."""

    metadata = {"render_modes": []}

    def __init__(self, robot: str = "nao-h25", gait: str = "frontal", action: str = "joints", episode_s: float = 10.0,
                 worlds: int = 1, result: str | None = None, settle_s: float | None = None,
                 start_noise_rad: float = 0.0, heading_weight: float | None = None,
                 drift_weight: float | None = None, accelerometer: bool = True,
                 joint_scale_rad: float = JOINT_SCALE_RAD, cold_start_s: float | None = None) -> None:
        setup = Setup(robot, gait, action, episode_s, worlds, result, settle_s, start_noise_rad, heading_weight,
                      drift_weight, accelerometer, joint_scale_rad)
        self.batch = WalkBatch(setup, rows=1, cold_start_s=cold_start_s)
        self.observation_keys = self.batch.observation_keys
        self.observation_space = spaces.Box(self.batch.low.astype(np.float32), self.batch.high.astype(np.float32),
                                            dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (self.batch.action_size,), dtype=np.float32)
        self._drawn, self._ended = False, True

    @property
    def commands(self) -> np.ndarray:
        """The servo commands (nu,) of the last tick: what the physics got (a world's delay aside)."""
        return self.batch.commands[0].copy()

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        if seed is not None or not self._drawn:
            self.batch.draw_worlds(self.np_random)
            self._drawn = True
        schedule = (options or {}).get("commands")  # a walk engine's: ((t, vx, vy, yaw), ...) instead of a drawn one
        if schedule is not None:
            if self.batch.gait.command is None:
                raise ValueError(f"gait {self.batch.gait.name} is not a walk engine: options['commands'] is for one")
            schedule = tuple(tuple(float(v) for v in segment) for segment in schedule)
        obs = self.batch.restart(_ONE, [self.np_random], schedule)[0]
        self._ended = False
        return obs, {}

    def step(self, action) -> tuple[np.ndarray, float, bool, bool, dict]:
        if self._ended:
            raise RuntimeError("the episode has ended: call reset() first")
        obs, reward = self.batch.step(np.asarray(action, dtype=float)[None], _ONE)
        score = self.batch.score
        terminated, truncated = bool(score.terminated[0]), bool(score.truncated[0])
        self._ended = terminated or truncated
        info = {"fitness": float(score.potential[0])} if self._ended else {}  # the episode's return: Task.score's
        return obs[0], float(reward[0]), terminated, truncated, info

    def close(self) -> None:
        self.batch.close()
