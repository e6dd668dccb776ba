"""The layout of MuJoCo's full physics state (time, qpos, qvel, act, ...) as the runner stores it,
and the states an episode starts from: the stand keyframe, or it with its joint angles perturbed."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

FULL = mujoco.mjtState.mjSTATE_FULLPHYSICS


@dataclass(frozen=True)
class StateLayout:
    """Slices of a full-physics state vector (..., nstate) for one model."""

    nq: int
    nv: int

    @classmethod
    def of(cls, model: mujoco.MjModel) -> StateLayout:
        return cls(model.nq, model.nv)

    def time(self, states: np.ndarray) -> np.ndarray:
        return states[..., 0]

    def qpos(self, states: np.ndarray) -> np.ndarray:
        return states[..., 1 : 1 + self.nq]

    def qvel(self, states: np.ndarray) -> np.ndarray:
        return states[..., 1 + self.nq : 1 + self.nq + self.nv]


def state_of(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    state = np.empty(mujoco.mj_stateSize(model, FULL))
    mujoco.mj_getState(model, data, state, FULL)
    return state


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
