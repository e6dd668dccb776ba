"""Choose the physics time step and integrator by measurement.

For each integrator and time step: stand 10 s, then march in place 10 s (knees and hips
swinging in anti-phase at 2 Hz, a harsher load than a walk). A setting is *stable* if no
NaN or MuJoCo warning appears, the robot does not fall while standing, and the marching
torso path stays within 1 cm (RMS) of a 0.5 ms RK4 reference. The fastest stable one wins.

    python benchmarks/timestep.py            # prints a table (markdown) and the choice
"""

from __future__ import annotations

import dataclasses
import time

import mujoco
import numpy as np

from gaitgen.robots import DEFAULT_ROBOT
from gaitgen.robots import biped as robot_biped
from gaitgen.robots.model import compile_robot

STEPS_S = (0.0005, 0.001, 0.002, 0.0025, 0.005)
INTEGRATORS = ("euler", "implicitfast", "rk4")


def march_targets(robot, seconds: float, rate_hz: float = 2.0) -> np.ndarray:
    """Control set-points at each 10 ms tick: anti-phase knee/hip swing around the stand pose."""
    ticks = int(seconds / robot.biped.physics.control_period)
    t = np.arange(ticks) * robot.biped.physics.control_period
    ctrl = np.tile(robot.stand_ctrl, (ticks, 1))
    ramp = np.clip(t / 1.0, 0, 1)
    for side, phase in (("L", 0.0), ("R", np.pi)):
        wave = ramp * np.sin(2 * np.pi * rate_hz * t + phase)
        ctrl[:, robot.joint_ids([f"{side}KneePitch"])[0]] += 0.35 * np.maximum(wave, 0)
        ctrl[:, robot.joint_ids([f"{side}HipPitch"])[0]] -= 0.18 * np.maximum(wave, 0)
    return ctrl


def run(robot, ctrl_ticks: np.ndarray) -> tuple[np.ndarray, bool, float]:
    """Simulate; return the torso path at each tick, whether it stayed healthy, and steps/s."""
    model = robot.model
    data = robot.new_data()
    sub = robot.control_substeps
    path = np.zeros((len(ctrl_ticks), 3))
    start = time.perf_counter()
    for i, ctrl in enumerate(ctrl_ticks):
        data.ctrl[:] = ctrl
        mujoco.mj_step(model, data, nstep=sub)
        path[i] = data.qpos[:3]
    elapsed = time.perf_counter() - start
    healthy = bool(np.isfinite(data.qpos).all()) and not any(w.number for w in data.warning)
    return path, healthy, len(ctrl_ticks) * sub / elapsed


def main() -> None:
    biped = robot_biped(DEFAULT_ROBOT)
    reference_robot = compile_robot(biped, dataclasses.replace(biped.physics, timestep=0.0005, integrator="rk4"))
    march = march_targets(reference_robot, 10.0)
    reference, _, _ = run(reference_robot, march)
    rows = []
    for integrator in INTEGRATORS:
        for dt in STEPS_S:
            robot = compile_robot(biped, dataclasses.replace(biped.physics, timestep=dt, integrator=integrator))
            stand, ok_stand, _ = run(robot, np.tile(robot.stand_ctrl, (1000, 1)))
            path, ok_march, speed = run(robot, march)
            rms = float(np.sqrt(np.mean(np.sum((path - reference) ** 2, axis=1)))) if ok_march else float("nan")
            stood = stand[:, 2].min() > 0.6 * robot.stand_height
            drift = float(np.linalg.norm(stand[-1, :2] - stand[0, :2]))
            stable = ok_stand and ok_march and stood and rms < 0.01
            rows.append((integrator, dt, stable, drift, rms, speed, speed * dt))
    print("| integrator | step (ms) | stable | stand drift 10 s (mm) | march RMS vs ref (mm) | steps/s | real-time factor |")
    print("|---|---|---|---|---|---|---|")
    for integrator, dt, stable, drift, rms, speed, rtf in rows:
        print(f"| {integrator} | {dt * 1e3:g} | {'yes' if stable else 'no'} | {drift * 1e3:.2f} | {rms * 1e3:.2f} | {speed:,.0f} | {rtf:.0f} |")
    best = max((r for r in rows if r[2]), key=lambda r: r[6])
    print(f"\nfastest stable: {best[0]} at {best[1] * 1e3:g} ms ({best[6]:.0f}x real time on one thread)")


if __name__ == "__main__":
    import argparse

    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args()  # --help; no options
    main()
