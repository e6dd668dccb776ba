"""Step response of a leg pitch servo, robot held in the air: commanded vs simulated angle,
and the joint's speed and motor torque against the motor's limits. Writes docs/servo-step.png.

    python benchmarks/servo_step.py [--joint LKneePitch] [--target 2.0] [--out docs/servo-step.png]

The command is the step slewed by `RobotModel.limit_targets` (max speed x 10 ms per tick),
as every gait's commands are. For comparison the same step runs on the previous servo (force
limited to the table max torque), compiled from the same table without the motor data.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from gaitgen.robots import DEFAULT_ROBOT, RobotModel  # noqa: E402
from gaitgen.robots import biped as robot_biped  # noqa: E402
from gaitgen.robots.model import compile_robot  # noqa: E402

SECONDS = 0.6
STEP_AT = 0.05
RE_MAX_24 = (0.0595, 8300.0)  # the leg motor: stall torque (N m), no-load speed (rpm)


def step_response(robot: RobotModel, joint: str, target: float) -> dict[str, np.ndarray]:
    """Time, command, angle, speed, actuator force and motor torque (force - damping x speed)."""
    model, data = robot.held_in_air()
    index = robot.joint_ids([joint])[0]
    dof, adr = model.joint(joint).dofadr[0], model.joint(joint).qposadr[0]
    damping = model.dof_damping[dof]
    commanded = robot.stand_ctrl.copy()
    rows = []
    for tick in range(int(SECONDS / robot.biped.physics.control_period)):
        goal = robot.stand_ctrl.copy()
        if tick * robot.biped.physics.control_period >= STEP_AT:
            goal[index] = target
        commanded = robot.limit_targets(goal, commanded)
        data.ctrl[:] = commanded
        for _ in range(robot.control_substeps):
            speed = data.qvel[dof]  # the forces of this step are computed at this state
            mujoco.mj_step(model, data)
            force = data.actuator_force[index]
            rows.append((data.time, commanded[index], data.qpos[adr], data.qvel[dof], force, force - damping * speed, speed))
    t, command, angle, speed, force, torque, speed_at_force = np.array(rows).T
    return {"t": t, "command": command, "angle": angle, "speed": speed, "force": force, "torque": torque,
            "speed_at_force": speed_at_force}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--joint", default="LKneePitch")
    parser.add_argument("--target", type=float, default=2.0)
    parser.add_argument("--out", default=str(Path(__file__).parents[1] / "docs" / "servo-step.png"))
    args = parser.parse_args()
    biped = robot_biped(DEFAULT_ROBOT)
    new = compile_robot(biped)
    old = compile_robot(dataclasses.replace(biped, joints=tuple(dataclasses.replace(j, stall_torque=0.0) for j in biped.joints)))
    joint = biped.joint(args.joint)
    damping = biped.servo.damping
    runs = {"motor line (now)": step_response(new, args.joint, args.target),
            "table max torque (before)": step_response(old, args.joint, args.target)}
    limit = {"motor line (now)": new.force_limit[new.joint_ids([args.joint])[0]],
             "table max torque (before)": old.force_limit[old.joint_ids([args.joint])[0]]}

    print(f"{args.joint} step {new.stand_ctrl[new.joint_ids([args.joint])[0]]:+.3f} -> {args.target:+.3f} rad, held in the air, "
          f"damping {damping:g} N m s/rad, max speed {joint.max_speed:g} rad/s, motor stall at the joint {joint.stall_torque:.2f} N m")
    print("| servo | force limit (N m) | limit / damping (rad/s) | peak speed (rad/s) | peak |actuator force| (N m) "
          "| peak |motor torque| (N m) | 90 % of the step at (s) |")
    print("|---|---|---|---|---|---|---|")
    for name, r in runs.items():
        start = r["angle"][0]
        reached = r["t"][np.argmax(np.abs(r["angle"] - start) >= 0.9 * abs(args.target - start))] - STEP_AT
        print(f"| {name} | {limit[name]:.3f} | {limit[name] / damping:.2f} | {np.abs(r['speed']).max():.2f} | "
              f"{np.abs(r['force']).max():.3f} | {np.abs(r['torque']).max():.3f} | {reached:.3f} |")

    fig, (ax_q, ax_v, ax_tw) = plt.subplots(1, 3, figsize=(15, 4.2))
    styles = {"motor line (now)": ("C0", "-"), "table max torque (before)": ("C3", "--")}
    r = runs["motor line (now)"]
    ax_q.plot(r["t"], r["command"], color="k", lw=1, label="command (slewed at max speed)")
    for name, r in runs.items():
        colour, line = styles[name]
        ax_q.plot(r["t"], r["angle"], color=colour, ls=line, label=f"angle, {name}")
        ax_v.plot(r["t"], r["speed"], color=colour, ls=line, label=name)
    ax_q.set(xlabel="time (s)", ylabel=f"{args.joint} (rad)", title="step response")
    ax_q.legend(fontsize=8)
    ax_v.axhline(joint.max_speed, color="k", lw=1, label=f"max speed {joint.max_speed:g} rad/s")
    ax_v.axhline(joint.max_torque / damping, color="C3", lw=0.8, ls=":", label=f"old bound {joint.max_torque / damping:.2f} rad/s")
    ax_v.set(xlabel="time (s)", ylabel="joint speed (rad/s)", title="speed against the motor limit")
    ax_v.legend(fontsize=8)
    w = np.linspace(0, joint.max_speed, 50)
    ax_tw.plot(w, limit["motor line (now)"] * (1 - w / joint.max_speed), color="C0", lw=1,
               label="model's line: limit - damping x speed")
    if joint.stall_torque:  # the motor's own line: stall torque and no-load speed through the reduction
        stall, rpm = RE_MAX_24
        no_load = rpm * 2 * np.pi / 60 / (joint.stall_torque / stall)
        w_motor = np.linspace(0, no_load, 50)
        ax_tw.plot(w_motor, joint.stall_torque * (1 - w_motor / no_load), color="k", lw=1,
                   label=f"RE-max 24 x reduction ({no_load:.2f} rad/s no-load)")
    for name, r in runs.items():
        colour, _ = styles[name]
        driving = r["torque"] * r["speed_at_force"] > 0
        ax_tw.plot(np.abs(r["speed_at_force"][driving]), np.abs(r["torque"][driving]), ".", ms=3, color=colour, label=name)
    ax_tw.set(xlabel="|joint speed| (rad/s)", ylabel="|motor torque| (N m)", title="torque-speed (driving samples)")
    ax_tw.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
