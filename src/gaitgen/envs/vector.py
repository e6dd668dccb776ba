"""`WalkVectorEnv`: N simulated robots as one Gymnasium `VectorEnv`, stepped together.

    envs = gymnasium.make_vec("gaitgen/Walk-v0", num_envs=32)   # or WalkVectorEnv(32, action="cpg")
    obs, info = envs.reset(seed=0)                             # (32, keys)
    obs, rewards, terminated, truncated, info = envs.step(envs.action_space.sample())

Every tick is one batched controller call for all N (the same `CommandShaper`, and for "cpg" the
result's own `GaitController`, as evaluation runs) and one `mujoco.rollout` call on C threads for
all live robots (`envs.physics`). A sub-environment restarts on its own, in Gymnasium's
NEXT_STEP autoreset mode (the default of gymnasium 1.x): the step after its episode ended (fell
or truncated) ignores its action, resets it and returns its first observation, with reward 0
and terminated = truncated = False. `info["fitness"]` (mask `info["_fitness"]`) is the ended
episodes' return, which is their `Task.score` fitness.

With `autoreset_mode=AutoresetMode.SAME_STEP` (what stable-baselines3's vector environments do, `envs.sb3`)
an ended sub-environment restarts in the step it ended: its observation is the new episode's first,
the last one is `info["final_obs"]` (mask `info["_final_obs"]`).

Seeding as `SyncVectorEnv`: `reset(seed=s)` seeds sub-environment i with s + i (or the list's
i-th seed), so sub-environment 0 steps exactly as `WalkEnv` reset with s.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from gaitgen.envs.actions import JOINT_SCALE_RAD
from gaitgen.envs.batch import Setup, WalkBatch


class WalkVectorEnv(VectorEnv):
    """`num_envs` robots of one `Setup` (its fields are the arguments) on `threads` rollout threads."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 8, robot: str = "nao-h25", gait: str = "frontal", action: str = "joints",
                 episode_s: float = 10.0, worlds: int = 1, result: str | None = None, settle_s: float | None = None,
                 start_noise_rad: float = 0.0, heading_weight: float | None = None,
                 drift_weight: float | None = None, accelerometer: bool = True,
                 joint_scale_rad: float = JOINT_SCALE_RAD, threads: int = 2,
                 autoreset_mode: AutoresetMode = AutoresetMode.NEXT_STEP) -> None:
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        if autoreset_mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
            raise ValueError(f"autoreset_mode must be NEXT_STEP or SAME_STEP, got {autoreset_mode}")
        self.metadata = {**self.metadata, "autoreset_mode": autoreset_mode}
        setup = Setup(robot, gait, action, episode_s, worlds, result, settle_s, start_noise_rad, heading_weight,
                      drift_weight, accelerometer, joint_scale_rad)
        self.batch = WalkBatch(setup, rows=num_envs, threads=threads)
        self.num_envs = num_envs
        self.observation_keys = self.batch.observation_keys
        self.single_observation_space = spaces.Box(self.batch.low.astype(np.float32),
                                                   self.batch.high.astype(np.float32), dtype=np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, (self.batch.action_size,), dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._rngs: list[np.random.Generator] | None = None
        self._ended = np.zeros(num_envs, dtype=bool)
        self._all = np.arange(num_envs)
        self.steps_simulated = 0  # physics steps run (a restart runs none)

    @property
    def commands(self) -> np.ndarray:
        """Each robot's servo commands (num_envs, nu) of the last tick."""
        return self.batch.commands.copy()

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed if isinstance(seed, int) else None)
        if seed is not None or self._rngs is None:
            seeds = seed if isinstance(seed, list) else [None if seed is None else seed + i
                                                         for i in range(self.num_envs)]
            if len(seeds) != self.num_envs:
                raise ValueError(f"give one seed a sub-environment ({self.num_envs}), got {len(seeds)}")
            self._rngs = [seeding.np_random(s)[0] for s in seeds]
            self.batch.draw_worlds(self._rngs[0])
        rows = np.arange(self.num_envs)
        obs = self.batch.restart(rows, self._rngs)
        self._ended[:] = False
        return obs, {}

    def step(self, actions) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        if self._rngs is None:
            raise RuntimeError("call reset() first")
        ended, batch, n = self._ended.copy(), self.batch, self.num_envs
        if not ended.any():  # the common tick: every robot steps, nothing restarts
            obs, rewards = batch.step(actions, self._all)
            self.steps_simulated += n * batch.robot.control_substeps
            return self._returned(obs, rewards, batch.score.terminated.copy(), batch.score.truncated.copy())
        live = np.flatnonzero(~ended)
        obs = np.empty((n, len(self.observation_keys)), dtype=np.float32)
        rewards, terminated, truncated = np.zeros(n), np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
        if live.size:
            obs[live], rewards[live] = batch.step(actions, live)
            terminated[live], truncated[live] = batch.score.terminated[live], batch.score.truncated[live]
            self.steps_simulated += live.size * batch.robot.control_substeps
        rows = np.flatnonzero(ended)  # NEXT_STEP: the sub-environments that ended last step start again
        obs[rows] = batch.restart(rows, [self._rngs[r] for r in rows])
        return self._returned(obs, rewards, terminated, truncated)

    def _returned(self, obs: np.ndarray, rewards: np.ndarray, terminated: np.ndarray,
                  truncated: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        """A step's return, the ended sub-environments' fitness in `info` (SAME_STEP: restarted now)."""
        batch = self.batch
        self._ended = terminated | truncated
        if not self._ended.any():
            return obs, rewards, terminated, truncated, {}
        info = {"fitness": np.where(self._ended, batch.score.potential, 0.0), "_fitness": self._ended.copy()}
        if self.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP:
            rows = np.flatnonzero(self._ended)
            info["final_obs"], info["_final_obs"] = obs.copy(), self._ended.copy()
            obs[rows] = batch.restart(rows, [self._rngs[r] for r in rows])
            self._ended[:] = False
        return obs, rewards, terminated, truncated, info

    def close_extras(self, **kwargs) -> None:
        self.batch.close()
