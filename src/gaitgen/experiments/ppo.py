"""PPO (stable-baselines3) on the batched environment, on a wall-time budget, with snapshots.

The policy trains on `WalkVecEnv(WalkVectorEnv(...))` (`envs.sb3`): every tick one batched
controller call and one `mujoco.rollout` call for all sub-environments. Every `budget / marks`
of training wall time (and before the first step) the policy is saved as a policy file (`snapshots/K.json`, `envs.policy`),
with the wall time and simulated steps it had cost, so a curve of "the walk you would have
after t" can be drawn after the run without the evaluations eating into the budget. A killed
run continues from its last snapshot (its spent wall time and steps carried over).

The hyperparameters (`PPO_SETTINGS`) are stable-baselines3's defaults but for a batch sized for
64 robots and 2 cores, a wider network, and a smaller initial action spread (std e^-1 of the
[-1, 1] action: at the default std 1 most actions clip at the bounds).
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any, Callable

from gaitgen.envs.batch import Setup
from gaitgen.envs.policy import write_policy
from gaitgen.errors import UsageError
from gaitgen.robots import load
from gaitgen.storage import atomic_write

PPO_SETTINGS = {"n_steps": 128, "batch_size": 2048, "n_epochs": 5, "learning_rate": 3e-4, "gamma": 0.99,
                "gae_lambda": 0.95, "clip_range": 0.2, "ent_coef": 0.0}
POLICY_KWARGS = {"net_arch": [128, 128], "log_std_init": -1.0}


def train(setup: Setup, seed: int, budget_s: float, out: Path, envs: int = 64, marks: int = 15,
          threads: int = 2, report: Callable[[dict[str, Any]], None] | None = None) -> dict[str, Any]:
    """Train until `budget_s` of wall time (this run's, resumed runs' added); `out/policy.json` is the
    last policy, `out/snapshots/K.json` the one after K / marks of the budget; `report` gets each
    snapshot's row. Returns progress.json. A run in `out` with another setup or seed is refused."""
    import torch
    from gymnasium.vector import AutoresetMode
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.logger import Logger

    from gaitgen.envs.sb3 import WalkVecEnv
    from gaitgen.envs.vector import WalkVectorEnv

    torch.set_num_threads(threads)
    progress_file = out / "progress.json"
    progress = json.loads(progress_file.read_text()) if progress_file.is_file() else {
        "setup": asdict(setup), "seed": seed, "envs": envs, "budget_s": budget_s, "wall_s": 0.0, "steps": 0,
        "ticks": 0, "snapshots": []}
    if (progress["setup"], progress["seed"]) != (asdict(setup), seed):
        raise UsageError(f"{out} holds a training run with other settings: choose another --out")
    if progress["wall_s"] >= budget_s:
        return progress
    venv = WalkVecEnv(WalkVectorEnv(envs, autoreset_mode=AutoresetMode.SAME_STEP, threads=threads, **asdict(setup)))
    venv.seed(seed)
    last = out / "policy.zip"
    if len(progress["snapshots"]) > 1 and last.is_file():
        model = PPO.load(str(last), env=venv, device="cpu")
    else:
        settings = {**PPO_SETTINGS, "batch_size": min(PPO_SETTINGS["batch_size"], PPO_SETTINGS["n_steps"] * envs)}
        model = PPO("MlpPolicy", venv, seed=seed, device="cpu", policy_kwargs=POLICY_KWARGS, **settings)
    robot = load(setup.robot)
    spent_wall, spent_steps = float(progress["wall_s"]), int(progress["steps"])
    every = budget_s / marks

    def save(path: Path, wall: float) -> None:
        write_policy(path, model, setup, robot, {"seed": seed, "wall_s": wall,
                                                 "steps_simulated": spent_steps + venv.steps_simulated,
                                                 "ticks": int(model.num_timesteps), "ppo": PPO_SETTINGS})

    def snapshot(mark: int, wall: float) -> None:
        save(out / "snapshots" / f"{mark}.json", wall)
        save(out / "policy.json", wall)
        progress.update(wall_s=wall, steps=spent_steps + venv.steps_simulated, ticks=int(model.num_timesteps))
        progress["snapshots"].append({"mark": mark, "wall_s": wall, "steps_simulated": progress["steps"],
                                      "ticks": progress["ticks"], "file": f"snapshots/{mark}.json"})
        atomic_write(progress_file, (json.dumps(progress, indent=1) + "\n").encode())
        if report:
            report({**progress["snapshots"][-1], "mean_return": _mean(venv.episode_returns[-100:])})

    class Budget(BaseCallback):
        """Stops at the budget and saves a snapshot at each mark (0: the untrained policy); saving is not charged."""

        def _on_training_start(self) -> None:
            if not progress["snapshots"]:
                snapshot(0, 0.0)
            self.clock, self.paused = time.perf_counter(), 0.0

        def _on_step(self) -> bool:
            wall = spent_wall + time.perf_counter() - self.clock - self.paused
            mark = progress["snapshots"][-1]["mark"] + 1
            if wall >= mark * every or wall >= budget_s:
                started = time.perf_counter()
                snapshot(mark, wall)
                self.paused += time.perf_counter() - started
            return wall < budget_s

    model.set_logger(Logger(folder=None, output_formats=[]))  # SB3's default makes a /tmp/SB3-<time> folder a run
    try:
        model.learn(total_timesteps=10**12, callback=Budget(), reset_num_timesteps=len(progress["snapshots"]) <= 1)
    finally:
        venv.close()
    return progress


def _mean(values: list[float]) -> float | None:
    return sum(values) / len(values) if values else None
