"""`WalkVecEnv`: `WalkVectorEnv` as a stable-baselines3 `VecEnv`, so PPO trains on the batched engine.

stable-baselines3 takes its own vector-environment interface, not Gymnasium's `VectorEnv`: an
ended sub-environment restarts in the same step (its last observation in
`info["terminal_observation"]`, `info["TimeLimit.truncated"]` for a truncation, which PPO
bootstraps from). `WalkVectorEnv` does that in its SAME_STEP autoreset mode; this class only
reshapes its returns. Needs the `rl` extra (`pip install 'gaitgen[rl]'`).

    venv = WalkVecEnv(WalkVectorEnv(32, action="cpg", accelerometer=False, autoreset_mode=AutoresetMode.SAME_STEP))
    model = stable_baselines3.PPO("MlpPolicy", venv, seed=0).learn(100_000)
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env import VecEnv

from gaitgen.envs.vector import WalkVectorEnv


class WalkVecEnv(VecEnv):
    """The stable-baselines3 face of a SAME_STEP `WalkVectorEnv` (the one it owns and closes)."""

    def __init__(self, envs: WalkVectorEnv) -> None:
        if envs.metadata["autoreset_mode"] != AutoresetMode.SAME_STEP:
            raise ValueError("WalkVecEnv needs a WalkVectorEnv made with autoreset_mode=AutoresetMode.SAME_STEP")
        self.envs = envs
        super().__init__(envs.num_envs, envs.single_observation_space, envs.single_action_space)
        self._actions: np.ndarray | None = None
        self.episode_returns: list[float] = []  # every ended episode's return (its Task fitness), in order

    @property
    def steps_simulated(self) -> int:
        return self.envs.steps_simulated

    def reset(self) -> np.ndarray:
        seed = self._seeds[0] if self._seeds and self._seeds[0] is not None else None
        obs, _ = self.envs.reset(seed=seed)
        self._reset_seeds()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, dtype=np.float32)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        obs, rewards, terminated, truncated, info = self.envs.step(self._actions)
        dones = terminated | truncated
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(dones):
            infos[i] = {"terminal_observation": info["final_obs"][i],
                        "TimeLimit.truncated": bool(truncated[i] and not terminated[i])}
            self.episode_returns.append(float(info["fitness"][i]))
        return obs, rewards.astype(np.float32), dones, infos

    def close(self) -> None:
        self.envs.close()

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self.envs, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self.envs, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        return [getattr(self.envs, method_name)(*method_args, **method_kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]
