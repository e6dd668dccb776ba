"""`gaitgen evolve`: a run of the optimiser, with a progress bar."""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path
from typing import Any

from gaitgen.cli.support import command, emit
from gaitgen.errors import Interrupted, UsageError
from gaitgen.options import positive, within


def default_out(config) -> Path:
    """runs/[ROBOT-]GAIT-OPTIMIZER-OSCILLATOR-sSEED: runs that differ in any of these never share a directory."""
    from gaitgen.robots import DEFAULT_ROBOT, biped

    robot = "" if config.robot == DEFAULT_ROBOT else f"{biped(config.robot).name}-"
    return Path("runs") / f"{robot}{Path(config.gait).stem}-{config.optimizer}-{config.oscillator}-s{config.seed}"


class _CtrlC:
    """SIGINT stops the run between two generations, not wherever it lands.

    A KeyboardInterrupt raised at an arbitrary point can land between a lock's acquire and the
    `with` that releases it (the progress bar's console lock, a thread pool's), and the process
    then hangs on its way out; here the first Ctrl-C sets a flag that the progress callback turns
    into KeyboardInterrupt once the generation's files are written; a second one interrupts at once.
    """

    def __enter__(self) -> _CtrlC:
        self.pressed = False
        self._old = signal.signal(signal.SIGINT, self._caught)
        return self

    def _caught(self, *_: Any) -> None:
        if self.pressed:
            raise KeyboardInterrupt
        self.pressed = True

    def check(self) -> None:
        if self.pressed:
            raise KeyboardInterrupt

    def __exit__(self, *_: Any) -> None:
        signal.signal(signal.SIGINT, self._old)


def cmd_evolve(args: argparse.Namespace) -> None:
    from gaitgen.evolve.config import RunConfig, resumed_config
    from gaitgen.evolve.run import evolve
    from gaitgen.report.progress import GenerationBar
    from gaitgen.robots import robot_key

    given = {"gait": args.gait, "optimizer": args.optimizer, "oscillator": args.oscillator,
             "population": args.population, "generations": args.generations, "seed": args.seed,
             "workers": args.workers, "backend": args.backend, "address": args.address, "episode_s": args.episode,
             "validate_s": args.validate, "worlds": args.worlds, "start_noise_rad": args.start_noise,
             "robot": None if args.robot is None else robot_key(args.robot),
             "budget_s": None if args.budget is None else 60.0 * args.budget}
    if args.gait is None and not (args.resume and args.out):
        raise UsageError("gaitgen evolve: give a GAIT to start a run, or --out DIR --resume to continue one")
    config = RunConfig(**{k: v for k, v in given.items() if v is not None})
    out = Path(args.out or default_out(config))
    if args.resume:
        config = resumed_config(out, given)
        _note_edited_gait(config.gait, out)
    try:
        with _CtrlC() as ctrl_c, GenerationBar(config.generations) as bar:
            def report(progress) -> None:
                bar.update(progress)
                ctrl_c.check()

            summary = evolve(config, out, resume=args.resume, report=report)
    except KeyboardInterrupt:
        raise Interrupted(f"interrupted: {out} keeps every finished generation (best.json, history.csv); "
                          f"continue with: gaitgen evolve --out {out} --resume") from None

    def human(s: dict[str, Any]) -> None:
        unit, rate = ("rad", f"{s['validation_yaw_rate_rps']:+.3f} rad/s") if s["turning"] else \
            ("m", f"{s['validation_speed_mps']:.3f} m/s")
        if s.get("tracking"):  # a walk engine: its fitness is how well it tracked its command schedule
            unit, rate = "(tracking)", "on the validation schedule"

        print(f"best fitness {s['best_fitness']:.3f} {unit} over {config.episode_s:g} s; validated "
              f"{s['best_validated_fitness']:.3f} {unit} over {config.validate_s:g} s "
              + (f"(fell at {s['validation_fall_time_s']:.2f} s)" if s["validation_fell"] else f"({rate}, no fall)"))
        if s["holdout_fitness"] is not None:
            print(f"champion: generation {s['champion_generation']}, chosen in held-out worlds "
                  f"(fitness {s['holdout_fitness']:.3f} {unit} there)")
        print(f"{s['generations']} generations, {s['evaluations']} evaluations, {s['wall_s']:.1f} s")
        print(f"wrote {s['out']}/ (best.json, history.csv, run.toml, plots/fitness.png)")
        print(f"replay it: gaitgen replay {s['best']} --seconds 30 --video {s['out']}/walk.mp4")

    emit(summary, args.json, human)


def _note_edited_gait(gait: str, out: Path) -> None:
    """A resume evolves the run's own copy of its gait file: say so on stderr when the file has changed since."""
    from gaitgen.evolve.run import GAIT_FILE
    from gaitgen.gaits import load_gait

    saved = out / GAIT_FILE
    try:
        current = load_gait(gait).source
    except UsageError:  # the path it was started with may not be there (or mean the same) from here
        return
    if saved.is_file() and current != saved.read_text(encoding="utf-8"):
        print(f"note: gait {gait} has changed since {out} was started; the resume evolves the run's own copy "
              f"({saved}); start a new --out to evolve the edited file", file=sys.stderr)


def _add_evolve(sub: argparse._SubParsersAction) -> None:
    from gaitgen.evolve.config import BACKENDS, RunConfig
    from gaitgen.evolve.optimizers import OPTIMIZERS
    from gaitgen.gaits import OSCILLATORS

    defaults = RunConfig()
    parser = command(sub, "evolve", "evolve a gait (GA or CMA-ES tuning a CPG, scored in MuJoCo)", cmd_evolve,
                     json_help="end with one JSON summary line on stdout")
    # Defaults are None here and filled in by RunConfig, so that --resume knows what was given again.
    parser.add_argument("gait", nargs="?", help="a shipped gait (frontal, ...) or a gait .toml file "
                        "(with --resume: read from the run)")
    parser.add_argument("--generations", type=positive(int, "--generations"),
                        help=f"generations in all (default {defaults.generations}; with --resume: extends the run)")
    parser.add_argument("--population", type=within(int, "--population", 2),
                        help="candidates a generation (default 2 x the number of genes)")
    parser.add_argument("--optimizer", choices=OPTIMIZERS, help=f"default {defaults.optimizer}")
    parser.add_argument("--oscillator", choices=OSCILLATORS, help=f"default {defaults.oscillator}")
    parser.add_argument("--seed", type=within(int, "--seed", 0), help=f"random seed, >= 0 (default {defaults.seed})")
    parser.add_argument("--workers", type=positive(int, "--workers"),
                        help=f"threads (default: the number of cores, {defaults.workers})")
    parser.add_argument("--backend", choices=BACKENDS, help=f"default {defaults.backend}")
    parser.add_argument("--address", help="Ray cluster address (with --backend ray)")
    parser.add_argument("--episode", type=positive(float, "--episode"), metavar="SECONDS",
                        help=f"episode length scored (default {defaults.episode_s:g})")
    parser.add_argument("--validate", type=positive(float, "--validate"), metavar="SECONDS",
                        help=f"episode each generation's best is validated on (default {defaults.validate_s:g})")
    parser.add_argument("--worlds", type=positive(int, "--worlds"),
                        help="score each candidate in the nominal world and K - 1 randomised ones (new each generation, "
                             "from the seed; ranges: the gait's [worlds] table); default: the gait's [worlds] count, or 1")
    parser.add_argument("--start-noise", type=within(float, "--start-noise", 0.0, 0.01), metavar="RAD",
                        help=f"each generation's episodes start with the joint angles off by N(0, RAD), drawn anew each "
                             f"generation, so no walk lives on one numerical trajectory (default {defaults.start_noise_rad:g}; "
                             "0: the exact stand keyframe)")
    parser.add_argument("--budget", type=positive(float, "--budget"), metavar="MINUTES",
                        help="wall-time budget: no generation starts after it (with --generations as the cap)")
    parser.add_argument("--out", help="run directory (default runs/GAIT-OPTIMIZER-OSCILLATOR-sSEED)")
    parser.add_argument("--resume", action="store_true",
                        help="continue the run in --out: its settings come from its run.toml")



def add_commands(sub: argparse._SubParsersAction) -> None:
    _add_evolve(sub)
