"""The layout of MuJoCo's full physics state (time, qpos, qvel, act, ...) as the runner stores it,
and the states an episode starts from: the stand keyframe, or it with its joint angles perturbed."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitgen.sensing.state import state_of


@dataclass(frozen=True)
class Start:
    """The stand keyframe with every hinge angle off by N(0, sigma_rad), drawn from a generator keyed
    by `key`: a walk that only survives the exact keyframe is a knife edge (it falls on the next
    MuJoCo release, in another engine and on the robot), so champions are checked from such starts."""

    sigma_rad: float
    key: tuple[int, ...]

    def apply(self, robot, state: np.ndarray) -> np.ndarray:
        out = state.copy()
        hinges = np.array([robot.model.joint(j.name).qposadr[0] for j in robot.biped.hinges])
        noise = np.random.default_rng(list(self.key)).normal(0.0, self.sigma_rad, hinges.size)
        out[1 + hinges] += noise  # a full state is (time, qpos, ...)
        return out


def initial_states(robot, count: int, starts=None) -> np.ndarray:
    """The robot's stand keyframe as full physics states, (count, nstate); `starts` (one `Start` or
    None a row) perturbs rows."""
    states = np.tile(state_of(robot.model, robot.new_data()), (count, 1))
    for row, start in enumerate(starts or ()):
        if start is not None:
            states[row] = start.apply(robot, states[row])
    return states
