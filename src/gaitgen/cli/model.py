"""Commands about the robot itself: model, stand, view, snapshot, bench."""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Any

from gaitgen.cli.support import command, emit, print_pairs, robot_of
from gaitgen.errors import UsageError
from gaitgen.options import positive, within


def cmd_model(args: argparse.Namespace) -> None:
    import mujoco

    robot = robot_of(args)
    if args.export:
        from gaitgen.storage import atomic_write, writable

        atomic_write(writable(Path(args.export)), robot.to_xml().encode())
    joints = [
        {"name": j.name, "lower_rad": j.lower, "upper_rad": j.upper, "max_torque_nm": j.max_torque,
         "servo_force_limit_nm": float(limit), "max_speed_rad_s": j.max_speed}
        for j, limit in zip(robot.biped.actuated, robot.force_limit)
    ]
    summary = {
        "robot": robot.biped.name,
        "dof": len(joints),
        "mass_kg": float(mujoco.mj_getTotalmass(robot.model)),
        "bodies": robot.model.nbody - 1,
        "timestep_s": robot.model.opt.timestep,
        "control_period_s": robot.biped.physics.control_period,
        "integrator": mujoco.mjtIntegrator(robot.model.opt.integrator).name.removeprefix("mjINT_").lower(),
        "slaved": dict(robot.biped.slaved),
        "description": robot.biped.description,
        "credit": robot.biped.credit,
        "file": robot.biped.mjcf or None,
        "roles": dict(robot.biped.roles),
        "joints": joints,
    }
    if args.export:
        summary["exported"] = args.export

    def human(s: dict[str, Any]) -> None:
        print(f"{s['robot']}: {s['dof']} DoF, {s['mass_kg']:.3f} kg, {s['bodies']} links, "
              f"step {s['timestep_s'] * 1e3:g} ms ({s['integrator']}), control every {s['control_period_s'] * 1e3:g} ms")
        print(s["description"] + (f"; {s['credit']}" if s["credit"] else ""))
        if s["file"]:
            print(f"read from {s['file']}")
        role = {joint: name for name, joint in s["roles"].items()}
        width = max(len(j["name"]) for j in s["joints"]) + 2
        print(f"{'joint':<{width}}{'role':<21}{'range (rad)':>18}{'max torque (N m)':>18}{'servo limit (N m)':>19}"
              f"{'max speed (rad/s)':>19}")
        for j in s["joints"]:
            print(f"{j['name']:<{width}}{role.get(j['name'], ''):<21}{j['lower_rad']:>+8.4f} .. {j['upper_rad']:<+8.4f}"
                  f"{j['max_torque_nm']:>16.3f}{j['servo_force_limit_nm']:>19.3f}{j['max_speed_rad_s']:>19.3f}")
        for follower, leader in s["slaved"].items():
            print(f"{follower} is slaved to {leader}")
        if "exported" in s:
            print(f"wrote {s['exported']} (open it with: python -m mujoco.viewer --mjcf {s['exported']})")

    emit(summary, args.json, human)


def _add_model(sub: argparse._SubParsersAction) -> None:
    parser = command(sub, "model", "the robot's joints, DoF and mass; export it as MJCF", cmd_model)
    parser.add_argument("--export", metavar="PATH", help="write a standalone MJCF file of the robot")


def cmd_stand(args: argparse.Namespace) -> None:
    from gaitgen.playback.stand import stand

    report = stand(robot_of(args), args.seconds).to_dict()
    emit(report, args.json, print_pairs)


def _add_stand(sub: argparse._SubParsersAction) -> None:
    parser = command(sub, "stand", "simulate the robot holding its stand pose", cmd_stand)
    parser.add_argument("--seconds", type=positive(float, "--seconds"), default=10.0, help="duration (default 10)")


def cmd_view(args: argparse.Namespace) -> None:
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise UsageError("no display found (DISPLAY is unset): use `gaitgen snapshot` or `gaitgen replay --video` instead")
    import mujoco.viewer

    robot = robot_of(args)
    mujoco.viewer.launch(robot.model, robot.new_data())


def _add_view(sub: argparse._SubParsersAction) -> None:
    command(sub, "view", "open MuJoCo's interactive viewer on the robot (needs a display)", cmd_view, json_help=None)


def cmd_snapshot(args: argparse.Namespace) -> None:
    from gaitgen.sim.render import frames, save_image
    from gaitgen.storage import writable

    path = writable(Path(args.out))
    if path.suffix.lower() != ".png":
        raise UsageError(f"--out must end in .png, got {args.out}")
    robot = robot_of(args)
    save_image(next(iter(frames(robot, [robot.stand_qpos], args.width, args.height))), path)
    print(f"wrote {path}")


def _add_snapshot(sub: argparse._SubParsersAction) -> None:
    parser = command(sub, "snapshot", "render a picture of the standing robot (headless)", cmd_snapshot,
                     json_help=None)
    parser.add_argument("--out", required=True, metavar="PATH.png", help="image file to write")
    # the model's offscreen framebuffer is 1280 x 720 (robots/scene.py)
    parser.add_argument("--width", type=within(int, "--width", 1, 1280), default=640, help="pixels, up to 1280 (default 640)")
    parser.add_argument("--height", type=within(int, "--height", 1, 720), default=480, help="pixels, up to 720 (default 480)")


def cmd_bench(args: argparse.Namespace) -> None:
    from gaitgen import bench

    robot = robot_of(args)
    if args.physics:
        summary = bench.physics(robot)
    else:
        summary = bench.engine(robot)
        try:  # the Gymnasium vector environment, when the rl extra is installed
            from gaitgen.envs.bench import vector_env_throughput
        except ImportError:
            summary["vector_env_over_open_loop"] = None
        else:
            vector = vector_env_throughput(robot.key or robot.biped.name)
            summary.update({k: vector[k] for k in ("vector_env_steps_per_s", "vector_env_over_open_loop")})
    emit(summary, args.json, print_pairs)


def _add_bench(sub: argparse._SubParsersAction) -> None:
    parser = command(sub, "bench", "throughput benchmarks (ratios against a baseline in the same process)", cmd_bench)
    parser.add_argument("--physics", action="store_true", help="plain physics: steps/s at 1 and 2 threads")




def add_commands(sub: argparse._SubParsersAction) -> None:
    for add in (_add_model, _add_stand, _add_view, _add_snapshot, _add_bench):
        add(sub)
