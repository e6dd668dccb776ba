"""One call from genes to metrics: build the CPGs, command, simulate, score.

Open-loop gaits run on the batched open-loop engine; gaits with a `[feedback]` table on the
batched closed loop (`sim.closed_loop`), their reflexes built from the same genes.

`validate` continues the episode of one candidate of the last call to a longer episode
instead of simulating it again from t = 0: the training episode's steps are kept, and the
physics goes on from the state its last chunk started from (a test shows both give the same
numbers). A gait with a [sprint] table runs every episode on its tau schedule
(`EpisodeConfig.for_gait`); its segments scale with the episode, so its validation runs again.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from gaitgen.control.gait import GaitController, command_chunks, gait_controller
from gaitgen.control.timeline import EpisodeConfig
from gaitgen.gaits import Gait, Genome
from gaitgen.robots import RobotModel
from gaitgen.sim.engine import Engine, closed_loop
from gaitgen.sim.in_worlds import simulate
from gaitgen.sim.task import Metrics, Task
from gaitgen.sim.trajectories import Trajectories
from gaitgen.sim.trials import SIGMA_RAD, trial_worlds
from gaitgen.sim.worlds import Ranges, World, draw

KEPT = 8  # candidates whose commands an evaluator keeps (a champion's checks reuse them)


def world_ranges(gait: Gait, episode_s: float, share: float = 1.0) -> Ranges:
    """The ranges a gait's random worlds are drawn from: its [worlds] table over the defaults,
    delays in ms turned into 10 ms ticks, pushes within the episode; `share` of the way from the
    nominal world (`Ranges.ramped`: a curriculum's early generations)."""
    table = dict(gait.world_ranges)
    fields = {key: table[key] for key in ("friction", "mass", "servo_gain", "bump_height_m", "slope_deg", "push_Ns")
              if key in table}
    fields.update(bump_field=gait.bump_field, bump_count=gait.bump_count)
    if "delay_ms" in table:
        fields["delay_ticks"] = tuple(int(round(ms / 10.0)) for ms in table["delay_ms"])
    ranges = Ranges(**fields, push_time_s=(min(1.0, episode_s / 2), max(episode_s - 1.0, episode_s / 2)))
    return ranges.ramped(share)


def gait_worlds(gait: Gait, episode_s: float, count: int, key: list[int], share: float = 1.0) -> tuple[World, ...]:
    """The nominal world and count - 1 drawn from the gait's ranges (bump fields along its target;
    `share` of the way from the nominal world) by a generator seeded with `key`: the same worlds
    wherever and whenever they are drawn."""
    rng = np.random.default_rng(key)
    return draw(rng, world_ranges(gait, episode_s, share), count, float(np.arctan2(*gait.target[::-1])))


class Evaluator:
    """Scores populations of one gait with one oscillator model on the local thread pool."""

    def __init__(self, robot: RobotModel, gait: Gait, oscillator: str, config: EpisodeConfig, workers: int) -> None:
        self.robot, self.gait, self.config = robot, gait, config.for_gait(gait)
        self.genome = Genome.of(gait, oscillator)
        self.task = Task.for_gait(robot, gait)
        self.joint_ids = robot.joint_ids(gait.joints)
        self.engine = Engine(robot, workers)
        self.steps_simulated = 0
        self.schedule: tuple = ()  # a walk engine's training commands, set per generation by the run (() the validation's)
        self.worlds: tuple[World, ...] = ()  # set per generation by the run: () is the nominal world alone, from the exact keyframe
        self._last: tuple[np.ndarray, EpisodeConfig, Trajectories] | None = None
        self._kept: dict = {}  # one candidate's commands by (genes, timeline), the last KEPT

    def close(self) -> None:
        self.engine.close()

    def commands(self, genes: np.ndarray, config: EpisodeConfig | None = None) -> np.ndarray:
        """Every tick's servo commands at once (the engine streams a population's; one candidate's are
        kept for its next episodes: its validation, trials and nominal run share them, and a CPG in
        Python costs about 1 s for 30 s of one robot)."""
        genes, config = np.atleast_2d(genes), self._config(config)
        key = (genes.tobytes(), config) if genes.shape[0] == 1 else None
        if key in self._kept:
            return self._kept[key]
        commands = np.concatenate(list(self._command_chunks(genes, config)), axis=1)
        if key is not None:
            self._kept = {**dict(list(self._kept.items())[-KEPT + 1 :]), key: commands}
        return commands

    def _config(self, config: EpisodeConfig | None) -> EpisodeConfig:
        """The timeline an episode runs on: the evaluator's (with the generation's command schedule), or
        the one given, on the gait's tau schedule."""
        if config is None:
            return dataclasses.replace(self.config, commands=self.schedule) if self.schedule else self.config
        return config.for_gait(self.gait)

    def controller(self, genes: np.ndarray, config: EpisodeConfig) -> GaitController:
        """The controller of candidates (rows, n) on `config`: the one place genes become CPGs and reflexes."""
        return gait_controller(self.robot, self.gait, self.genome, genes, config)

    def _command_chunks(self, genes: np.ndarray, config: EpisodeConfig, start_tick: int = 0):
        return command_chunks(self.robot, self.controller(genes, config), config, start_tick)

    def trajectories(self, genes: np.ndarray, config: EpisodeConfig | None = None, keep_qpos: bool = False) -> Trajectories:
        config = self._config(config)
        genes = np.atleast_2d(genes)
        if self.gait.closed_loop:
            traj = closed_loop(self.robot, self.controller(genes, config), config, self.task, self.engine.workers,
                               keep_qpos)
            self.steps_simulated += traj.steps_simulated
            self._last = (genes, config, traj)
            return traj
        traj = self.engine.simulate(self._command_chunks(genes, config), config, self.task, keep_qpos=keep_qpos,
                                    population=genes.shape[0])
        self.steps_simulated += traj.steps_simulated
        self._last = (genes, config, traj)
        return traj

    def score(self, traj: Trajectories, config: EpisodeConfig | None = None) -> Metrics:
        """The task's metrics of an episode run on `config` (default: the evaluator's timeline), whose
        command schedule a walk engine is scored on."""
        return self.task.score(traj, (config or self.config).commands)

    def __call__(self, genes: np.ndarray, config: EpisodeConfig | None = None) -> Metrics:
        if self.worlds:
            return self._in_worlds(np.atleast_2d(genes), self._config(config))
        config = self._config(config)
        return self.score(self.trajectories(genes, config), config)

    def _in_worlds(self, genes: np.ndarray, config: EpisodeConfig) -> Metrics:
        """Every candidate in every world of `self.worlds` (the nominal one first): fitness is the
        mean over the worlds (or over its `[worlds] worst` worst ones: a walk that falls in one
        world of four then loses what it gains in the others), the other metrics the nominal world's."""
        k, population = len(self.worlds), len(genes)
        traj = self.in_each(genes, self.worlds, config)
        nominal = np.arange(population) * k
        self._last = (genes, config, traj.rows(nominal))
        every = self.score(traj, config)
        values = {f.name: getattr(every, f.name) for f in dataclasses.fields(Metrics)}
        chosen = {name: (tuple(v[i] for i in nominal) if name == "failure" else v[nominal]) for name, v in values.items()}
        worst = self.gait.worlds_worst or k
        chosen["fitness"] = np.sort(every.fitness.reshape(population, k), axis=1)[:, : min(worst, k)].mean(axis=1)
        return Metrics(**chosen)

    def in_each(self, genes: np.ndarray, worlds: tuple[World, ...], config: EpisodeConfig) -> Trajectories:
        """Every candidate of `genes` in every one of `worlds`: one row each, candidate by candidate."""
        k, population = len(worlds), len(genes)
        rows_worlds = [world for _ in range(population) for world in worlds]
        if self.gait.closed_loop:
            return self.in_rows(np.repeat(genes, k, axis=0), rows_worlds, config)
        commands = np.repeat(self.commands(genes, config), k, axis=0)
        traj = simulate(self.robot, rows_worlds, config, self.task, commands=commands, workers=self.engine.workers)
        self.steps_simulated += traj.steps_simulated
        return traj

    def in_rows(self, genes: np.ndarray, worlds: list[World], config: EpisodeConfig) -> Trajectories:
        """Candidate i of `genes` (rows, n) in `worlds[i]`: one row each, in one batch."""
        if self.gait.closed_loop:
            traj = simulate(self.robot, worlds, config, self.task, workers=self.engine.workers,
                            controllers=lambda rows: self.controller(genes[rows], config))
        else:
            traj = simulate(self.robot, worlds, config, self.task, commands=self.commands(genes, config),
                            workers=self.engine.workers)
        self.steps_simulated += traj.steps_simulated
        return traj

    def trials(self, genes: np.ndarray, episode_s: float, count: int, key: list[int],
               sigma_rad: float = SIGMA_RAD) -> Metrics:
        """One candidate (genes (n,)) from `count` perturbed starts of the nominal world (`sim.trials`),
        over `episode_s`: one metrics row a trial."""
        config = dataclasses.replace(self.config, episode_s=episode_s)
        return self.score(self.in_each(np.atleast_2d(genes)[:1], trial_worlds(count, key, sigma_rad), config), config)

    def nominal(self, genes: np.ndarray, episode_s: float) -> Metrics:
        """One candidate (genes (n,)) over `episode_s` in the nominal world, from t = 0 (a replay's numbers)."""
        config, genes = dataclasses.replace(self.config, episode_s=episode_s), np.atleast_2d(genes)[:1]
        if self.gait.closed_loop:
            traj = closed_loop(self.robot, self.controller(genes, config), config, self.task, self.engine.workers)
        else:
            traj = self.engine.simulate(self.commands(genes, config), config, self.task)
        self.steps_simulated += traj.steps_simulated
        return self.score(traj, config)

    def stops(self, genes: np.ndarray, walks_s: tuple[float, ...], stand_s: float) -> Metrics:
        """Copies of one candidate (genes (n,)) from the exact keyframe, copy k walking walks_s[k]
        seconds before its soft stop (`GaitController.stop`), then standing to stand_s after the
        longest walk: one metrics row a copy, in one batch (a fall is a stop that did not hold)."""
        if self.gait.command is not None:
            raise ValueError("a walk engine stops on its (0, 0, 0) command, not by a soft stop")
        genes = np.repeat(np.atleast_2d(genes)[:1], len(walks_s), axis=0)
        config = dataclasses.replace(self.config, episode_s=max(walks_s) + stand_s)
        controller = self.controller(genes, config)
        dt = self.robot.biped.physics.control_period
        controller.stop_at(np.round((config.settle_s + np.asarray(walks_s)) / dt).astype(int))
        if self.gait.closed_loop:
            traj = closed_loop(self.robot, controller, config, self.task, self.engine.workers)
        else:
            traj = self.engine.simulate(command_chunks(self.robot, controller, config), config, self.task,
                                        population=len(walks_s))
        self.steps_simulated += traj.steps_simulated
        return self.score(traj, config)

    def validate(self, index: int, episode_s: float) -> Metrics:
        """Candidate `index` of the last call over `episode_s` seconds in the first world of the call
        (the nominal floor, from the generation's start: the exact keyframe when the call had no
        worlds), its training episode continued where that is the same physics (`continues`), else
        run again (`validate_again`)."""
        continues = self.continues(index, episode_s)  # raises before any evaluation
        genes, config, earlier = self._last
        # a walk engine validates on the validation schedule, not on its generation's training one
        longer = dataclasses.replace(self.config if self.gait.command else config, episode_s=episode_s)
        if not continues:
            return self._again(genes[index : index + 1], self.worlds[:1] or None, longer)
        row = earlier.rows(np.array([index]))
        start_tick = int(row.chunk_step[0]) // self.robot.control_substeps
        traj = self.engine.simulate(self.commands(genes[index : index + 1], longer)[:, start_tick:], longer, self.task,
                                    resume=row)
        self.steps_simulated += traj.steps_simulated
        return self.score(traj, longer)

    def continues(self, index: int, episode_s: float) -> bool:
        """Whether `validate(index, episode_s)` continues candidate `index`'s training episode (open
        loop, one world with nothing but a start of its own, no tau schedule, no fall yet): cheap,
        so done at once; the others are the same episode from t = 0 (`validate_again`)."""
        if self._last is None:
            raise RuntimeError("validate() before any evaluation")
        _, config, earlier = self._last
        first = self.worlds[0] if self.worlds else World()
        plain = dataclasses.replace(first, start=None) == World() and len(self.worlds) <= 1
        fell = earlier.fall_step[index] >= 0
        return not (fell or episode_s < config.episode_s or self.gait.closed_loop or config.tau_factors or not plain)

    def validate_again(self, genes: np.ndarray, firsts: list[World] | None, episode_s: float) -> Metrics:
        """Candidates (rows, n) over `episode_s` from t = 0 on the evaluator's timeline, row i in
        `firsts[i]` (its generation's first world; None: no worlds, the exact keyframe): the
        validations `validate` runs again, several generations' in one batch (a run's champion
        picks wait for them), each row's numbers those it has alone (every row runs on its own)."""
        return self._again(np.atleast_2d(genes), firsts, dataclasses.replace(self.config, episode_s=episode_s))

    def _again(self, genes: np.ndarray, firsts: list[World] | tuple[World, ...] | None,
               longer: EpisodeConfig) -> Metrics:
        if firsts is not None:
            return self.score(self.in_rows(genes, list(firsts), longer), longer)
        saved, longer = self._last, self._config(longer)  # no worlds: the plain episode; the last call's kept
        try:
            return self.score(self.trajectories(genes, longer), longer)
        finally:
            self._last = saved
