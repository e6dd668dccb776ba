"""How high a result's swing foot rises on the nominal floor: what a bump of a given height asks.

Each foot's sole (the robot's sole boxes, `Foot.sole_name`) is followed over a replay, every tick after the
first `--skip` seconds: the height of its centre above where it stands flat (a flat foot's lift)
and of its lowest corner (a foot that rolls heel to toe keeps one corner low: what catches a
bump's edge). The figures are each one's 95th percentile (the swing's top without the odd
stumble), in mm: a box higher than both is stepped into, not over. A walk engine replays at
`--command` (robustness' (0.2, 0, 0) by default), any other result on its own gait.

    python benchmarks/foot_clearance.py walk frontal-robust runs/x/best.json [--json]
"""

from __future__ import annotations

import argparse
import itertools
import json
import platform
import sys

import mujoco
import numpy as np

from gaitgen.errors import UsageError
from gaitgen.playback.replay import replay
from gaitgen.results import read_result

CORNERS = np.array(list(itertools.product((-1.0, 1.0), repeat=3)))  # a box's 8 corners, in half sizes


def sole_heights(model: mujoco.MjModel, qpos: np.ndarray, soles: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """(ticks, soles) twice: each sole box's centre above its flat height (its half thickness) and
    its lowest corner above the floor (z = 0), at each qpos row."""
    data = mujoco.MjData(model)
    centre, lowest = np.empty((len(qpos), len(soles))), np.empty((len(qpos), len(soles)))
    for t, q in enumerate(qpos):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        for k, g in enumerate(soles):
            corners = data.geom_xpos[g] + (CORNERS * model.geom_size[g]) @ data.geom_xmat[g].reshape(3, 3).T
            centre[t, k] = data.geom_xpos[g][2] - model.geom_size[g][2]
            lowest[t, k] = corners[:, 2].min()
    return centre, lowest


def clearance(name: str, seconds: float, skip_s: float, command: tuple[float, float, float]) -> dict:
    result = read_result(name)
    model = result.robot.model
    try:
        soles = [model.geom(foot.sole_name).id for foot in result.robot.biped.feet]
    except KeyError:
        raise UsageError(f"{name}: its robot's sole boxes have no names in its model") from None
    metrics, traj = replay(result, seconds, keep_qpos=True, command=command if result.gait.command else None)
    substeps = result.robot.control_substeps
    qpos = traj.qpos[0][::substeps]
    qpos = qpos[~np.isnan(qpos[:, 0])][int(round(skip_s / result.robot.biped.physics.control_period)):]
    if len(qpos) == 0:
        raise UsageError(f"{name}: fell before {skip_s:g} s: nothing to measure")
    centre, lowest = sole_heights(model, qpos, soles)

    def p95(heights: np.ndarray) -> dict[str, float]:
        return {model.geom(g).name: round(float(np.percentile(heights[:, k], 95)) * 1e3, 1) for k, g in enumerate(soles)}

    return {"result": name, "command": list(command) if result.gait.command else None,
            "speed_mps": round(float(metrics.speed_mps[0]), 3), "fell": bool(metrics.fell[0]),
            "centre_p95_mm": p95(centre), "lowest_corner_p95_mm": p95(lowest)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", nargs="+", help="result files or shipped names")
    parser.add_argument("--seconds", type=float, default=10.0, help="replay length (default 10)")
    parser.add_argument("--skip", type=float, default=3.0, help="seconds left out at the start (default 3)")
    parser.add_argument("--command", default="0.2,0,0", help="a walk engine's vx,vy,yaw (default 0.2,0,0)")
    parser.add_argument("--json", action="store_true", help="one JSON object on stdout")
    args = parser.parse_args(argv)
    try:
        command = tuple(float(v) for v in args.command.split(","))
        if len(command) != 3:
            raise ValueError
    except ValueError:
        print(f"error: --command: three numbers vx,vy,yaw, got {args.command!r}", file=sys.stderr)
        return 2
    if not 0 <= args.skip < args.seconds:
        print(f"error: --skip must be within 0..--seconds, got {args.skip:g}", file=sys.stderr)
        return 2
    try:
        rows = [clearance(name, args.seconds, args.skip, command) for name in args.results]
    except UsageError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    out = {"machine": f"{platform.machine()}, {platform.python_version()}", "seconds": args.seconds, "rows": rows}
    if args.json:
        print(json.dumps(out))
    else:
        for row in rows:
            lifts = ", ".join(f"{k} {v:g} / {row['lowest_corner_p95_mm'][k]:g} mm" for k, v in row["centre_p95_mm"].items())
            print(f"{row['result']}: {row['speed_mps']:.3f} m/s{' (fell)' if row['fell'] else ''}; "
                  f"swing top, centre / lowest corner: {lifts}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
