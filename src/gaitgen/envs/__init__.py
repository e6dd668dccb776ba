"""The simulated robot as a Gymnasium environment (`WalkEnv`) and a native vector environment
(`WalkVectorEnv`), registered as `gaitgen/Walk-v0` (joint targets) and `gaitgen/WalkCPG-v0`
(modulations of the gait's shipped result): `import gaitgen.envs`, then
`gymnasium.make("gaitgen/Walk-v0")` or `gymnasium.make_vec("gaitgen/WalkCPG-v0", num_envs=32)`;
`gymnasium.make("gaitgen.envs:gaitgen/Walk-v0")` imports it itself. Gymnasium 1.x loads no plugin
entry points, so the import is what registers them. Needs `pip install 'gaitgen[rl]'`."""

from __future__ import annotations

import gymnasium

from gaitgen.envs.env import WalkEnv
from gaitgen.envs.vector import WalkVectorEnv

IDS = {"gaitgen/Walk-v0": "joints", "gaitgen/WalkCPG-v0": "cpg"}

for _id, _action in IDS.items():
    if _id not in gymnasium.registry:
        gymnasium.register(_id, entry_point="gaitgen.envs.env:WalkEnv",
                           vector_entry_point="gaitgen.envs.vector:WalkVectorEnv", kwargs={"action": _action})

__all__ = ["IDS", "WalkEnv", "WalkVectorEnv"]
