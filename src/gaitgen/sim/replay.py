"""Replaying a result file: the same engine, any episode length, optionally a video."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gaitgen.errors import UsageError
from gaitgen.evolve.files import read_result
from gaitgen.gaits import Gait, parse_gait
from gaitgen.robots import load
from gaitgen.sim.episode import EpisodeConfig
from gaitgen.sim.evaluate import Evaluator

VIDEO_FPS = 25


@dataclass(frozen=True)
class Result:
    """A best.json made usable: its gait, oscillator model and unit genes."""

    path: Path
    data: dict[str, Any]
    gait: Gait
    oscillator: str
    genes: np.ndarray

    @property
    def name(self) -> str:
        return self.path.stem if self.path.stem != "best" else self.path.parent.name


def load_result(path: Path) -> Result:
    data = read_result(path)
    robot = load()
    if data.get("robot", robot.biped.name) != robot.biped.name:
        raise UsageError(f"result file {path} is for robot {data['robot']}, not {robot.biped.name}")
    gait_field = data["gait"]
    if not isinstance(gait_field, dict) or "toml" not in gait_field:
        raise UsageError(f"result file {path}: field 'gait' must hold the gait's TOML text")
    gait = parse_gait(gait_field["toml"], f"{gait_field.get('name', '?')} (in {path})", robot.joint_names)
    try:
        genes = gait.codec(data["oscillator"]).encode(data["parameters"])
    except UsageError as error:
        raise UsageError(f"result file {path}: {error}") from None
    return Result(path, data, gait, data["oscillator"], genes)


def replay(result: Result, seconds: float, keep_qpos: bool = False):
    """Metrics (and the trajectories) of the result's gait over `seconds` of episode."""
    settle = float(result.data.get("settle_s", EpisodeConfig.settle_s))
    config = EpisodeConfig(episode_s=seconds, settle_s=settle)
    evaluator = Evaluator(load(), result.gait, result.oscillator, config, workers=1)
    try:
        traj = evaluator.trajectories(result.genes[None], keep_qpos=keep_qpos)
        return evaluator.score(traj), traj
    finally:
        evaluator.close()


def video_frames(traj, fps: int = VIDEO_FPS) -> list[np.ndarray]:
    """qpos samples at the video's frame rate, up to the fall (or the end)."""
    qpos = traj.qpos[0]
    every = max(1, int(round(1.0 / (fps * traj.timestep))))
    samples = qpos[::every]
    return [q for q in samples if np.isfinite(q).all()]
