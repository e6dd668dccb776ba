"""The walk engine's figures (issue "A walk engine"), for one or more engine results (e.g. the runs of
several seeds): median and minimum over them where there are several.

- random joystick schedules: `gaitgen drive --random 20 --seconds 60` (a new command every 2-4 s):
  falls and RMS tracking error over every segment's last second;
- start and stop: from standing, (0.3, 0, 0) for 6 s, then (0, 0, 0): the first time the forward
  speed over the last 0.5 s reaches 90 % of 0.3 m/s, the torso's travel during the stop (the 1.5 s
  after the request) and its drift over the 5 s after that;
- goto: `gaitgen drive --goto 2,1,1.57`: fell, error, time;
- the box's edges: one command held 12 s (EDGES), the velocity measured over the last 3 s;
- the lean: `gaitgen replay RESULT --seconds 10 --command 0.2,0,0`'s torso pitch (5th percentile,
  median, 95th, degrees; > 0 forward);
- with --robustness, `gaitgen robustness RESULT` (the engine commanded its default, (0.2, 0, 0)):
  cases survived of the suite, the largest push survived from each side, bump field survived and
  crossed, slopes, and which way the cases fell.

    python benchmarks/walk_engine.py [RESULT ...] [--schedules 20] [--robustness] [--json]
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
from pathlib import Path

import numpy as np

GAITGEN = str(Path(sys.executable).with_name("gaitgen"))


def _json(*args: str) -> dict:
    done = subprocess.run([GAITGEN, *args, "--json"], capture_output=True, text=True, check=True)
    return json.loads(done.stdout)


def start_stop(result_name: str) -> dict:
    from gaitgen.drive.velocity import read_velocities, run_schedules
    from gaitgen.results import read_result
    from gaitgen.sensing.posture import heading_track

    result = read_result(result_name)
    segments = read_velocities("0:0.3,0,0 6:0,0,0", result.gait.command)
    traj = run_schedules(result, [segments], 14.0)
    dt = traj.timestep
    torso = traj.torso[0]
    heading = heading_track(traj.start[3:7], torso[:, 3:7])[1:]
    step = np.diff(torso[:, :2], axis=0, prepend=traj.start[None, :2])
    forward = np.cos(heading) * step[:, 0] + np.sin(heading) * step[:, 1]
    window = int(round(0.5 / dt))
    speed = np.convolve(forward, np.ones(window), "valid") / (window * dt)  # speed[i]: the 0.5 s ending at step i + window
    reached = np.flatnonzero(speed >= 0.9 * 0.3)
    at = lambda s: torso[min(int(round(s / dt)) - 1, len(torso) - 1), :2]  # noqa: E731
    return {"fell": bool(traj.fall_step[0] >= 0),
            "to_90_percent_s": None if not reached.size else round(float((reached[0] + window) * dt), 3),
            "stop_travel_m": round(float(np.linalg.norm(at(7.5) - at(6.0))), 4),
            "drift_after_stop_m": round(float(np.linalg.norm(at(12.5) - at(7.5))), 4)}


EDGES = ("0.3,0,0", "0.2,0,0", "0.1,0,0", "-0.1,0,0", "0,0.15,0", "0,-0.15,0", "0,0.08,0", "0,0,1", "0,0,-1", "0,0,0.5",
         "0.1,0.1,0", "0.1,0,0.8", "0.15,0.08,0.5")


def edges(result_name: str) -> list[dict]:
    """One command held 12 s each (the box's ends on each axis, some inside): measured over the last 3 s."""
    from gaitgen.drive.velocity import read_velocities, run_schedules, segment_table
    from gaitgen.results import read_result

    result = read_result(result_name)
    schedules = [read_velocities(f"0:{c}", result.gait.command) for c in EDGES]
    traj = run_schedules(result, schedules, 12.0)
    rows = segment_table(traj, schedules, 12.0, last_s=3.0)
    return [{"command": row["command"], "measured": [row["vx"], row["vy"], row["yaw_rate"]],
             "fell": bool(traj.fall_step[row["schedule"]] >= 0)} for row in rows]


def figures(result: str, schedules: int, robustness: bool) -> dict:
    random = _json("drive", "--random", str(schedules), "--seconds", "60", "--engine", result)
    out = {"result": result, "random": {k: random[k] for k in ("schedules", "falls", "rms_vx", "rms_vy", "rms_yaw")},
           "start_stop": start_stop(result), "edges": edges(result)}
    out["goto"] = {k: v for k, v in _json("drive", "--goto", "2,1,1.57", "--engine", result).items() if k != "end_pose"}
    out["torso_pitch_deg"] = _json("replay", result, "--seconds", "10", "--command", "0.2,0,0")["torso_pitch_deg"]
    if robustness:
        suite = _json("robustness", result)
        out["robustness"] = {k: suite[k] for k in ("survived", "total", "max_push_Ns", "max_bump_m", "max_bump_crossed_m",
                                                   "max_slope_deg", "falls_to")}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", nargs="*", default=["walk"])
    parser.add_argument("--schedules", type=int, default=20)
    parser.add_argument("--robustness", action="store_true")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    rows = [figures(r, args.schedules, args.robustness) for r in args.results]
    summary = {"machine": f"{platform.processor() or platform.machine()}, {platform.python_version()}", "engines": rows}
    if len(rows) > 1:
        for key in ("falls", "rms_vx", "rms_vy", "rms_yaw"):
            values = [row["random"][key] for row in rows]
            summary[f"{key}_median"], summary[f"{key}_worst"] = float(np.median(values)), float(max(values))
    print(json.dumps(summary, indent=None if args.json else 2))


if __name__ == "__main__":
    main()
