"""Scenes: a floor, a light and the simulation options, with one robot or several in lanes.

The robot builder (`spec.build_spec`) knows nothing of the world; a scene attaches robot specs
to a floor, as MuJoCo Menagerie's scene files include a robot file. Every copy comes from
`build_spec`, so a lane's robot has exactly the single robot's numbers (an MJCF text round trip
would round them to 6 digits).

Lanes cannot touch: every contact bit a robot uses for itself (Nao's leg-against-leg bits) is
moved to a bit of its own lane, so only the floor is shared, and `lanes_scene` checks that no
geom pair across lanes can collide. MuJoCo solves each constraint island on its own, so a
robot's run in a lane is its single-robot run up to floating-point rounding.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from gaitgen.errors import UsageError
from gaitgen.robots.biped import FLOOR_CONTACT, Biped, Physics, new_spec
from gaitgen.robots.servo import ServoSettings
from gaitgen.robots.spec import build_spec

LANE_SPACING = 1.0  # m between lanes: far more than a fallen Nao's reach, and the contacts are filtered anyway
SHARED_BITS = 0b11  # contact bits every lane shares (the floor's and the robot-touches-floor bit)
MAX_LANES = 14  # lane k's own bits are the robot's bits above SHARED_BITS shifted by 2k (31-bit masks)
FULL = mujoco.mjtState.mjSTATE_FULLPHYSICS
_INTEGRATORS = {
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
}


def floor_spec(name: str, physics: Physics) -> mujoco.MjSpec:
    """The world without robots: options, offscreen buffer, a checker floor and a light."""
    spec = new_spec(name)
    furnish(spec, physics)
    return spec


def furnish(spec: mujoco.MjSpec, physics: Physics) -> None:
    """Add the world to a spec: options, offscreen buffer, a checker floor and a light."""
    spec.option.timestep = physics.timestep
    spec.option.integrator = _INTEGRATORS[physics.integrator]
    spec.option.iterations = physics.iterations
    spec.option.ls_iterations = physics.ls_iterations
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 720
    grid = spec.add_texture(
        name="grid", type=mujoco.mjtTexture.mjTEXTURE_2D, builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=[0.22, 0.42, 0.25], rgb2=[0.26, 0.48, 0.29], width=256, height=256,
    )
    textures = [""] * int(mujoco.mjtTextureRole.mjNTEXROLE)  # one slot per role: MjSpec's attach reads them all
    textures[int(mujoco.mjtTextureRole.mjTEXROLE_RGB)] = grid.name
    spec.add_material(name="grid", textures=textures, texrepeat=[8, 8], reflectance=0.05)
    spec.worldbody.add_light(pos=[0, 0, 3], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
                             diffuse=[0.7, 0.7, 0.7])
    spec.worldbody.add_geom(
        name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05], material="grid",
        friction=physics.floor_friction, contype=FLOOR_CONTACT[0], conaffinity=FLOOR_CONTACT[1], condim=3,
    )


def robot_scene(biped: Biped, physics: Physics | None = None, servo: ServoSettings | None = None) -> mujoco.MjSpec:
    """One robot on the floor, its names as the robot spec has them (the world added to its spec)."""
    scene = build_spec(biped, servo)
    furnish(scene, physics or biped.physics)
    return scene


def _attach(scene: mujoco.MjSpec, child: mujoco.MjSpec, biped: Biped, prefix: str, y: float) -> None:
    frame = scene.worldbody.add_frame(pos=[0.0, y, 0.0])
    frame.attach_body(child.body(biped.root), prefix, "")


@dataclass(frozen=True)
class Lanes:
    """A compiled scene of robots in lanes and where each lane's robot lives in it."""

    model: mujoco.MjModel
    qpos_index: np.ndarray  # (lanes, robot nq): scene qpos address of each single-robot qpos entry
    qvel_index: np.ndarray  # (lanes, robot nv)
    ctrl_index: np.ndarray  # (lanes, robot nu)
    offsets: np.ndarray  # (lanes,) y of each lane

    def initial_state(self, stand_qpos: np.ndarray) -> np.ndarray:
        """Every robot in the given single-robot pose, moved to its lane: a full physics state."""
        data = mujoco.MjData(self.model)
        for k, y in enumerate(self.offsets):
            qpos = stand_qpos.copy()
            qpos[1] += y
            data.qpos[self.qpos_index[k]] = qpos
        mujoco.mj_forward(self.model, data)
        state = np.empty(mujoco.mj_stateSize(self.model, FULL))
        mujoco.mj_getState(self.model, data, state, FULL)
        return state

    def lane_states(self, lane: int, states: np.ndarray) -> np.ndarray:
        """Scene full states (n, nstate) -> the lane robot's own (time, qpos, qvel), in its lane's frame."""
        nq = self.model.nq
        qpos = states[:, 1 + self.qpos_index[lane]]
        qpos[:, 1] -= self.offsets[lane]
        qvel = states[:, 1 + nq + self.qvel_index[lane]]
        return np.concatenate([states[:, :1], qpos, qvel], axis=1)


def lanes_scene(biped: Biped, single: mujoco.MjModel, joint_names: tuple[str, ...], lanes: int) -> Lanes:
    """One floor and `lanes` robots, lane k at y = k * LANE_SPACING (centred on y = 0)."""
    if not 1 <= lanes <= MAX_LANES:
        raise UsageError(f"a race has 1 to {MAX_LANES} lanes, got {lanes}")
    scene = floor_spec(f"{biped.name}-lanes", biped.physics)
    offsets = (np.arange(lanes) - (lanes - 1) / 2) * LANE_SPACING
    children = []  # the child specs must outlive the attach calls
    for k, y in enumerate(offsets):
        child = build_spec(biped)
        children.append(child)
        for geom in child.geoms:
            geom.contype = lane_bits(geom.contype, k)
            geom.conaffinity = lane_bits(geom.conaffinity, k)
        _attach(scene, child, biped, lane_prefix(k), float(y))
    model = scene.compile()
    qpos_index, qvel_index = [], []
    for k in range(lanes):
        qpos, qvel = np.empty(single.nq, dtype=int), np.empty(single.nv, dtype=int)
        for j in range(single.njnt):
            merged = model.joint(lane_prefix(k) + single.joint(j).name)
            size_q = len(single.joint(j).qpos0)
            size_v = 6 if size_q == 7 else 1
            qpos[single.jnt_qposadr[j] : single.jnt_qposadr[j] + size_q] = merged.qposadr[0] + np.arange(size_q)
            qvel[single.jnt_dofadr[j] : single.jnt_dofadr[j] + size_v] = merged.dofadr[0] + np.arange(size_v)
        qpos_index.append(qpos)
        qvel_index.append(qvel)
    ctrl_index = np.array([[model.actuator(lane_prefix(k) + n).id for n in joint_names] for k in range(lanes)])
    result = Lanes(model, np.array(qpos_index), np.array(qvel_index), ctrl_index, offsets)
    _check_isolated(result, single)
    return result


def lane_prefix(lane: int) -> str:
    """The prefix of lane `lane`'s robot's names (bodies, joints, actuators, sensors) in a race scene."""
    return f"lane{lane}/"


def lane_bits(mask: int, lane: int) -> int:
    return (mask & SHARED_BITS) | ((mask & ~SHARED_BITS) << (2 * lane))


def _check_isolated(scene: Lanes, single: mujoco.MjModel) -> None:
    """No geom of one lane can collide with a geom of another (MuJoCo's contype/conaffinity rule)."""
    model = scene.model
    lane_of = np.full(model.ngeom, -1)
    for k in range(len(scene.offsets)):
        bodies = {model.body(lane_prefix(k) + single.body(b).name).id for b in range(1, single.nbody)}
        lane_of[np.isin(model.geom_bodyid, list(bodies))] = k
    ct, ca = model.geom_contype.astype(np.int64), model.geom_conaffinity.astype(np.int64)
    touch = ((ct[:, None] & ca[None, :]) | (ct[None, :] & ca[:, None])) != 0
    across = (lane_of[:, None] != lane_of[None, :]) & (lane_of[:, None] >= 0) & (lane_of[None, :] >= 0)
    if (touch & across).any():
        raise ValueError("race scene: geoms of different lanes can collide (contact bits overlap)")
