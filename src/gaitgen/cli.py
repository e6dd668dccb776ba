"""The `gaitgen` command line: one sub-command per job, `--json` for machines, exit 2 on bad input."""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from pathlib import Path
from typing import Any, Callable

from gaitgen.cli_support import Parser, emit, positive, print_pairs
from gaitgen.errors import UsageError


# --- commands ------------------------------------------------------------------------------

def _robot():
    from gaitgen.robots import load

    return load("nao")


def cmd_model(args: argparse.Namespace) -> None:
    import mujoco

    robot = _robot()
    if args.export:
        from gaitgen.storage import atomic_write, writable

        atomic_write(writable(Path(args.export)), robot.to_xml().encode())
    joints = [
        {"name": j.name, "lower_rad": j.lower, "upper_rad": j.upper, "max_torque_nm": j.max_torque,
         "max_speed_rad_s": j.max_speed}
        for j in robot.biped.actuated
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
        "joints": joints,
    }
    if args.export:
        summary["exported"] = args.export

    def human(s: dict[str, Any]) -> None:
        print(f"{s['robot']}: {s['dof']} DoF, {s['mass_kg']:.3f} kg, {s['bodies']} links, "
              f"step {s['timestep_s'] * 1e3:g} ms ({s['integrator']}), control every {s['control_period_s'] * 1e3:g} ms")
        print(f"{'joint':<16}{'range (rad)':>20}{'max torque (N m)':>18}{'max speed (rad/s)':>19}")
        for j in s["joints"]:
            print(f"{j['name']:<16}{j['lower_rad']:>+9.4f} .. {j['upper_rad']:<+8.4f}{j['max_torque_nm']:>16.3f}{j['max_speed_rad_s']:>19.3f}")
        for follower, leader in s["slaved"].items():
            print(f"{follower} is slaved to {leader}")
        if "exported" in s:
            print(f"wrote {s['exported']} (open it with: python -m mujoco.viewer --mjcf {s['exported']})")

    emit(summary, args.json, human)


def _add_model(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("model", help="the robot's joints, DoF and mass; export it as MJCF")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--export", metavar="PATH", help="write a standalone MJCF file of the robot")
    parser.set_defaults(func=cmd_model)


def cmd_stand(args: argparse.Namespace) -> None:
    from gaitgen.sim.stand import stand

    report = stand(_robot(), args.seconds).to_dict()
    emit(report, args.json, print_pairs)


def _add_stand(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("stand", help="simulate the robot holding its stand pose")
    parser.add_argument("--seconds", type=positive(float, "--seconds"), default=10.0, help="duration (default 10)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(func=cmd_stand)


def cmd_view(args: argparse.Namespace) -> None:
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise UsageError("no display found (DISPLAY is unset): use `gaitgen snapshot` or `gaitgen replay --video` instead")
    import mujoco.viewer

    robot = _robot()
    mujoco.viewer.launch(robot.model, robot.new_data())


def _add_view(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("view", help="open MuJoCo's interactive viewer on the robot (needs a display)")
    parser.set_defaults(func=cmd_view)


def cmd_snapshot(args: argparse.Namespace) -> None:
    from gaitgen.report.render import frames, save_png
    from gaitgen.storage import writable

    path = writable(Path(args.out))
    if path.suffix.lower() != ".png":
        raise UsageError(f"--out must end in .png, got {args.out}")
    robot = _robot()
    save_png(next(iter(frames(robot, [robot.stand_qpos], args.width, args.height))), path)
    print(f"wrote {path}")


def _add_snapshot(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("snapshot", help="render a picture of the standing robot (headless)")
    parser.add_argument("--out", required=True, metavar="PATH.png", help="image file to write")
    parser.add_argument("--width", type=positive(int, "--width"), default=640)
    parser.add_argument("--height", type=positive(int, "--height"), default=480)
    parser.set_defaults(func=cmd_snapshot)


def cmd_bench(args: argparse.Namespace) -> None:
    from gaitgen import bench

    if args.physics:
        summary = bench.physics(_robot())
    else:
        summary = bench.engine(_robot())
    emit(summary, args.json, print_pairs)


def _add_bench(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("bench", help="throughput benchmarks (ratios against a baseline in the same process)")
    parser.add_argument("--physics", action="store_true", help="plain physics: steps/s at 1 and 2 threads")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(func=cmd_bench)



def cmd_evolve(args: argparse.Namespace) -> None:
    from gaitgen.evolve.run import RunConfig, evolve

    config = RunConfig(
        gait=args.gait, optimizer=args.optimizer, oscillator=args.oscillator, population=args.population,
        generations=args.generations, seed=args.seed, workers=args.workers, backend=args.backend,
        address=args.address, episode_s=args.episode, validate_s=args.validate,
    )
    out = Path(args.out or Path("runs") / f"{Path(args.gait).stem}-{args.optimizer}-s{args.seed}")
    from gaitgen.report.progress import GenerationBar

    with GenerationBar(config.generations) as bar:
        summary = evolve(config, out, resume=args.resume, report=bar.update)

    def human(s: dict[str, Any]) -> None:
        print(f"best fitness {s['best_fitness']:.3f} m over {config.episode_s:g} s; validated "
              f"{s['best_validated_fitness']:.3f} m over {config.validate_s:g} s "
              f"({s['validation_speed_mps']:.3f} m/s, {'fell' if s['validation_fell'] else 'no fall'})")
        print(f"{s['generations']} generations, {s['evaluations']} evaluations, {s['wall_s']:.1f} s")
        print(f"wrote {s['out']}/ (best.json, history.csv, run.toml, plots/fitness.png)")
        print(f"replay it: gaitgen replay {s['best']} --seconds 30 --video {s['out']}/walk.mp4")

    emit(summary, args.json, human)


def _add_evolve(sub: argparse._SubParsersAction) -> None:
    from gaitgen.evolve.run import BACKENDS, RunConfig
    from gaitgen.evolve.optimizers import OPTIMIZERS
    from gaitgen.gaits import OSCILLATORS

    defaults = RunConfig()
    parser = sub.add_parser("evolve", help="evolve a gait (GA or CMA-ES tuning a CPG, scored in MuJoCo)")
    parser.add_argument("gait", help="a shipped gait (frontal, ...) or a gait .toml file")
    parser.add_argument("--generations", type=positive(int, "--generations"), default=defaults.generations)
    parser.add_argument("--population", type=int, default=None, help="default: 2 x the number of genes")
    parser.add_argument("--optimizer", choices=OPTIMIZERS, default=defaults.optimizer)
    parser.add_argument("--oscillator", choices=OSCILLATORS, default=defaults.oscillator)
    parser.add_argument("--seed", type=int, default=defaults.seed)
    parser.add_argument("--workers", type=positive(int, "--workers"), default=defaults.workers,
                        help=f"threads (default: the number of cores, {defaults.workers})")
    parser.add_argument("--backend", choices=BACKENDS, default=defaults.backend)
    parser.add_argument("--address", help="Ray cluster address (with --backend ray)")
    parser.add_argument("--episode", type=positive(float, "--episode"), default=defaults.episode_s,
                        metavar="SECONDS", help=f"episode length scored (default {defaults.episode_s:g})")
    parser.add_argument("--validate", type=positive(float, "--validate"), default=defaults.validate_s,
                        metavar="SECONDS", help="episode length each generation's best is validated on")
    parser.add_argument("--out", help="run directory (default runs/GAIT-OPTIMIZER-sSEED)")
    parser.add_argument("--resume", action="store_true", help="continue the run in --out from its checkpoint")
    parser.add_argument("--json", action="store_true", help="end with one JSON summary line on stdout")
    parser.set_defaults(func=cmd_evolve)


def cmd_replay(args: argparse.Namespace) -> None:
    from gaitgen.sim.replay import VIDEO_FPS, load_result, replay, video_frames

    result = load_result(Path(args.result))
    video = None
    if args.video:
        from gaitgen.storage import writable

        video = writable(Path(args.video))
    metrics, traj = replay(result, args.seconds, keep_qpos=video is not None)
    summary = {"name": result.name, "gait": result.gait.name, "seconds": args.seconds, **metrics.row(0)}
    if video is not None:
        from gaitgen.report.render import frames, save_video

        count = save_video(frames(_robot(), video_frames(traj)), video, VIDEO_FPS)
        summary["video"] = str(video)
        summary["video_frames"] = count

    def human(s: dict[str, Any]) -> None:
        fall = f"fell at {s['fall_time_s']:.2f} s" if s["fell"] else "did not fall"
        print(f"{s['gait']} over {s['seconds']:g} s: {s['speed_mps']:.3f} m/s, {s['distance_m']:.2f} m along the "
              f"target, drift {s['drift_m']:.3f} m, heading change {s['heading_change_rad']:+.2f} rad, {fall}")
        print(f"fitness {s['fitness']:.3f}, cost of transport {s['cost_of_transport']:.2f}")
        if "video" in s:
            print(f"wrote {s['video']} ({s['video_frames']} frames)")

    emit(summary, args.json, human)


def _add_replay(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("replay", help="run a result file's gait and report (optionally a video)")
    parser.add_argument("result", metavar="RESULT.json")
    parser.add_argument("--seconds", type=positive(float, "--seconds"), default=30.0, help="episode (default 30)")
    parser.add_argument("--video", metavar="PATH.mp4", help="write a video following the robot")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(func=cmd_replay)


def cmd_experiment(args: argparse.Namespace) -> None:
    from gaitgen.experiments import registry

    experiment = registry()[args.name]
    out = Path(args.out or Path("runs") / "experiments" / args.name)
    out.mkdir(parents=True, exist_ok=True)
    summary = experiment.run(args, out)
    summary.setdefault("out", str(out))
    emit(summary, args.json, print_pairs)


def _add_experiment(sub: argparse._SubParsersAction) -> None:
    from gaitgen.experiments import registry

    parser = sub.add_parser("experiment", help="run one of the thesis' experiments")
    names = parser.add_subparsers(dest="name", required=True, metavar="NAME", parser_class=Parser)
    for name, experiment in registry().items():
        one = names.add_parser(name, help=experiment.help, description=experiment.help)
        one.add_argument("--out", help="directory for the plot and CSV (default runs/experiments/NAME)")
        one.add_argument("--json", action="store_true", help="print the summary as one JSON object")
        experiment.add_arguments(one)
        one.set_defaults(func=cmd_experiment)


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="gaitgen", description=__doc__)
    from gaitgen import __version__

    parser.add_argument("--version", action="version", version=f"gaitgen {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=Parser)
    for add in _COMMANDS:
        add(sub)
    for module in COMMAND_MODULES:
        importlib.import_module(module).add_command(sub)
    return parser


# Commands that live beside their feature, each module with add_command(subparsers).
COMMAND_MODULES: tuple[str, ...] = ("gaitgen.sim.race", "gaitgen.sim.motion", "gaitgen.report.html")

_COMMANDS: list[Callable[[argparse._SubParsersAction], None]] = [
    _add_model, _add_stand, _add_view, _add_snapshot, _add_evolve, _add_replay, _add_bench, _add_experiment,
]


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    try:
        args = build_parser().parse_args(argv)
        args.func(args)
    except UsageError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
