"""An evolution run: ask/tell generations, validation of the best on a long episode,
an atomic checkpoint every generation, exact resume, and the run directory's files.

    run/                       (--out)
      run.toml                 the resolved configuration
      gait.toml                the gait file's text, what a resume evolves
      history.csv              one row a generation
      checkpoint               optimiser + random state + history (atomic, every generation)
      best.json                the best validated gait so far, self-contained and replayable (a run in
                               worlds ends by choosing it in held-out worlds: evolve/holdout.py)
      plots/fitness.png        best and mean fitness per generation
      lock                     held (flock) by the process working in the directory

history.csv is rewritten every generation, best.json every CHAMPION_EVERY_S and the plot every
PLOT_EVERY_S seconds, all at the end, so a run can be watched and an interrupted one replayed; a
validation that runs from t = 0 waits for the next champion pick (`evolve/validations.py`).
"""

from __future__ import annotations

import dataclasses
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from gaitgen import __version__
from gaitgen.control.timeline import EpisodeConfig
from gaitgen.errors import UsageError
from gaitgen.evolve.champion import champion as pick_champion
from gaitgen.evolve.champion import checker, nominal, reported_trials
from gaitgen.evolve.config import RunConfig, differing_setting, resolved, resume_view
from gaitgen.evolve.files import fitness_figure, read_checkpoint, run_lock, write_checkpoint, write_csv, write_toml
from gaitgen.evolve.holdout import HOLDOUT_WORLDS, holdout_worlds, score_holdout
from gaitgen.evolve.optimizers import make_optimizer
from gaitgen.evolve.validations import pending, settle, validate_best
from gaitgen.gaits import Gait, Genome, load_gait, parse_gait
from gaitgen.plotting import save_png
from gaitgen.results import result_data, write_result
from gaitgen.robots import load
from gaitgen.sim.distributed import RayEvaluator
from gaitgen.sim.evaluate import Evaluator, gait_worlds
from gaitgen.sim.state import Start
from gaitgen.sim.worlds import World
from gaitgen.storage import atomic_write

GAIT_FILE = "gait.toml"  # the run's own copy of its gait file: a resume reads it, not the path given
TRAIN_KEY = 2**32 - 3  # the training starts' stream beside a run's seed and generation
COMMAND_KEY = 2**32 - 5  # the training commands' stream
PLOT_EVERY_S = 10.0  # a plot costs about 0.15 s: redrawn every generation it would cost a tenth of a run
# best.json's champion is picked again at most this often (and after the last generation): each pick
# checks a new top entry (perturbed starts, the keyframe's episode), which cost a walk engine's run
# 44 % of its time when picked every generation. The final champion is the same either way: every
# entry's checks are a function of the entry, and the final pick runs down the whole ranking.
CHAMPION_EVERY_S = 60.0


@dataclass
class Progress:
    """What a progress display is told after each generation."""

    generation: int
    generations: int
    best: float
    mean: float
    best_ever: float
    evaluations_per_s: float
    elapsed_s: float


def make_evaluator(config: RunConfig, gait: Gait, episode: EpisodeConfig):
    robot = load(config.robot)
    if config.backend == "ray":

        return RayEvaluator(robot, gait, config.oscillator, episode, config.workers, config.address)

    return Evaluator(robot, gait, config.oscillator, episode, config.workers)


def evolve(config: RunConfig, out: Path, resume: bool = False,
           report: Callable[[Progress], None] | None = None) -> dict[str, Any]:
    """Run (or continue) the evolution; returns the summary printed by `gaitgen evolve --json`."""
    config.check()
    robot = load(config.robot)
    gait = run_gait(config, out, resume, robot)
    genome = Genome.of(gait, config.oscillator)
    run = resolved(config, gait, genome)
    episode = EpisodeConfig(episode_s=config.episode_s, settle_s=config.settle_s)
    evaluator = make_evaluator(run, gait, episode)  # first: a bad backend or address writes nothing
    try:
        with run_lock(out):
            state = _start(run, gait, out, resume)
            return _generations(run, gait, genome, episode, evaluator, state, out, report)
    finally:
        evaluator.close()


def run_gait(config: RunConfig, out: Path, resume: bool, robot) -> Gait:
    """The gait a run evolves: resumed, the copy in its directory (the path it was started with may be
    relative to another directory, or name another file by now); else the gait named."""
    saved = out / GAIT_FILE
    if resume and saved.is_file():
        return parse_gait(saved.read_text(encoding="utf-8"), f"{config.gait} (the copy in {saved})", robot)
    return load_gait(config.gait, robot)


def _generations(config: RunConfig, gait: Gait, genome: Genome, episode: EpisodeConfig, evaluator,
                 state: dict[str, Any], out: Path, report: Callable[[Progress], None] | None) -> dict[str, Any]:
    """The ask / evaluate / tell loop from the state's generation on; each generation's files."""
    population = config.population
    done = int(state["generation"])
    optimizer = make_optimizer(config.optimizer, genome.size, population, config.seed)
    if state["optimizer"] is not None:
        optimizer.restore(state["optimizer"])
    history: list[dict[str, Any]] = state["history"]
    archive: list[dict[str, Any]] = state["archive"]
    evaluations = int(state["evaluations"])
    steps = int(history[-1].get("steps_simulated", 0)) if history else 0  # before this process (a resumed run)
    clock = time.perf_counter() - float(state["wall_s"])
    plotted = picked = -np.inf

    def first_world(generation: int):
        return (generation_worlds(config, gait, generation) or (None,))[0]

    def save(generations_done: int) -> None:  # the checkpoint (atomic) and history.csv
        write_checkpoint(out / "checkpoint", {
            "config": resume_view(config), "generation": generations_done,
            "optimizer": optimizer.state(), "history": history, "archive": archive,
            "evaluations": evaluations, "wall_s": time.perf_counter() - clock,
        })
        write_csv(out / "history.csv", history)

    for generation in range(done, config.generations):
        if config.budget_s is not None and time.perf_counter() - clock >= config.budget_s:
            break  # the wall-time budget is spent: the run ends as if this were its last generation
        started = time.perf_counter()
        genes = optimizer.ask()
        evaluator.worlds = generation_worlds(config, gait, generation)
        evaluator.schedule = generation_commands(config, gait, generation)
        metrics = evaluator(genes)
        optimizer.tell(metrics.fitness)
        best = int(np.argmax(metrics.fitness))
        evaluations += len(genes) + 1
        archive.append({
            "generation": generation,
            "genes": genes[best].tolist(),
            "metrics": metrics.row(best),
            "validation": validate_best(evaluator, best, config.validate_s),  # None: waits for `settle`
        })
        failures = [f for f in metrics.failure if f]
        history.append({
            "generation": generation,
            "evaluations": evaluations,
            "best": float(metrics.fitness[best]),
            "mean": float(metrics.fitness.mean()),
            "std": float(metrics.fitness.std()),
            "best_validated": np.nan if pending(archive) else max(a["validation"]["fitness"] for a in archive),
            "failed": len(failures),
            "failure": failures[0] if failures else "",
            "wall_s": round(time.perf_counter() - clock, 3),
            "steps_simulated": steps + evaluator.steps_simulated,  # physics steps so far, validations included
        })
        due = time.perf_counter() - picked >= CHAMPION_EVERY_S  # the checks cost episodes: not every generation
        if due:
            settle(evaluator, archive, history, config.validate_s, first_world)
        save(generation + 1)
        if due:
            _write_best(config, gait, genome, episode, archive, out,
                        checker(evaluator, config.seed, config.validate_s, False, gait), evaluator)
            picked = time.perf_counter()
        if time.perf_counter() - plotted >= PLOT_EVERY_S:
            _plot(history, out / "plots" / "fitness.png", config)
            plotted = time.perf_counter()
        if report:
            report(Progress(generation + 1, config.generations, history[-1]["best"], history[-1]["mean"],
                            max(h["best"] for h in history), (len(genes) + 1) / (time.perf_counter() - started),
                            time.perf_counter() - clock))
    if pending(archive):  # the last generations' validations, before anything ranks them
        settle(evaluator, archive, history, config.validate_s, first_world)
        save(len(archive))
    if (config.worlds or 1) > 1 and archive:  # the champion of a run in worlds: the best in held-out ones
        score_holdout(evaluator, holdout_worlds(config.seed, gait, config.episode_s), archive)
    # the final choice: the checks of every generation and the long episode (`evolve/champion.py`)
    champion = _write_best(config, gait, genome, episode, archive, out,
                           checker(evaluator, config.seed, config.validate_s, True, gait), evaluator)
    if history:  # the finished curve (the last generation, or where the budget ended the run)
        _plot(history, out / "plots" / "fitness.png", config)
    validation = champion["nominal"]  # the result file's: from the exact keyframe
    return {
        "best_fitness": champion["metrics"]["fitness"],
        "best_validated_fitness": validation["fitness"],
        "validation_speed_mps": validation["speed_mps"],
        "validation_yaw_rate_rps": validation["yaw_rate_rps"],
        "turning": bool(gait.turn),
        "tracking": gait.command is not None,
        "validation_fell": validation["fell"],
        "validation_fall_time_s": validation["fall_time_s"],
        "champion_generation": champion["generation"],
        "trials": reported_trials(champion),
        "long_episode": champion.get("long"),
        "holdout_fitness": champion.get("holdout"),
        "generations": len(history),
        "evaluations": evaluations,
        "wall_s": time.perf_counter() - clock,
        "out": str(out),
        "best": str(out / "best.json"),
    }


def generation_commands(config: RunConfig, gait: Gait, generation: int) -> tuple:
    """A walk engine's command schedule for a generation, drawn from (seed, generation) like its worlds:
    every candidate follows the same commands; () for a gait without a [command] box."""
    if gait.command is None:
        return ()
    rng = np.random.default_rng([config.seed, generation, COMMAND_KEY])
    return gait.command.schedule(config.settle_s + config.episode_s, rng)


def generation_worlds(config: RunConfig, gait: Gait, generation: int) -> tuple:
    """The worlds every candidate of a generation is scored in: the nominal one and worlds - 1 drawn
    from the gait's ranges with a generator seeded by (seed, generation), so a resumed run, any
    number of workers and the Ray backend see the same worlds. Each starts from the stand pose with
    its joint angles off by N(0, start_noise_rad) (drawn from (seed, generation, world)): with a new
    start each generation the optimiser cannot climb one numerical trajectory (a knife edge). With
    `[worlds] ramp_generations` the drawn ranges grow from the nominal world's to the full ones over
    that many generations (a curriculum, as legged RL's terrain curricula)."""
    worlds = (World(),)
    if (config.worlds or 1) > 1:
        share = min(1.0, generation / gait.worlds_ramp) if gait.worlds_ramp else 1.0
        worlds = gait_worlds(gait, config.episode_s, config.worlds, [config.seed, generation], share)
    if not config.start_noise_rad:
        return () if len(worlds) == 1 else worlds
    return tuple(dataclasses.replace(w, start=Start(config.start_noise_rad, (config.seed, generation, TRAIN_KEY, k)))
                 for k, w in enumerate(worlds))


def _write_best(config: RunConfig, gait: Gait, genome: Genome, episode: EpisodeConfig,
                archive: list[dict[str, Any]], out: Path, check, evaluator) -> dict[str, Any]:
    """best.json from the champion so far (`champion.champion`: the best validated, or after a run in
    worlds the best in held-out worlds, that passes `check`); returns it."""
    champion = pick_champion(archive, check)
    validation = nominal(evaluator, champion, config.validate_s)  # what its replay shows
    run = {"optimizer": config.optimizer, "seed": config.seed, "population": config.population}
    holdout = {"worlds": HOLDOUT_WORLDS, "fitness": champion["holdout"]} if "holdout" in champion else None
    write_result(out / "best.json", result_data(robot=load(config.robot),
        gait=gait, genome=genome, genes=np.asarray(champion["genes"]), run=run, generation=champion["generation"],
        metrics=champion["metrics"], validation=validation, episode=episode,
        validation_s=config.validate_s, holdout=holdout, trials=reported_trials(champion),
        long=champion.get("long"), stops=champion.get("stops")))
    return champion


def _start(config: RunConfig, gait: Gait, out: Path, resume: bool) -> dict[str, Any]:
    """Fresh state, or the checkpoint's after checking it belongs to this configuration."""
    fresh = {"optimizer": None, "history": [], "archive": [], "generation": 0, "evaluations": 0, "wall_s": 0.0}
    if resume:
        state = read_checkpoint(out / "checkpoint")
        saved = state["config"]
        key = differing_setting(out, config)
        if key is not None:
            raise UsageError(
                f"--resume: {key} differs from the checkpoint's ({getattr(config, key)!r} vs {saved.get(key)!r})")
        if int(state["generation"]) > config.generations:
            raise UsageError(f"--generations {config.generations}: the run in {out} already has "
                             f"{state['generation']} generations")
        _write_run_toml(config, gait, out)
        return state
    if (out / "checkpoint").exists():
        raise UsageError(f"{out} already holds a run: pass --resume to continue it, or choose another --out")
    try:
        (out / "plots").mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise UsageError(f"cannot create output directory {out}: {error.strerror}") from None
    if not os.access(out, os.W_OK):
        raise UsageError(f"output directory {out} is not writable")
    _write_run_toml(config, gait, out)
    return fresh


def _write_run_toml(config: RunConfig, gait: Gait, out: Path) -> None:
    """The resolved configuration; rewritten when a resume extends the run's generations."""
    table = {k: v for k, v in dataclasses.asdict(config).items()}
    table["gaitgen_version"] = __version__
    table["gait_name"] = gait.name
    if not (out / GAIT_FILE).is_file():
        atomic_write(out / GAIT_FILE, gait.source.encode("utf-8"))
    write_toml(out / "run.toml", table)


def _plot(history: list[dict[str, Any]], path: Path, config: RunConfig) -> None:
    title = f"{config.gait}: {config.optimizer}, {config.oscillator}, seed {config.seed}"
    save_png(fitness_figure(history, config.episode_s, config.validate_s, title), path)
