"""The result file (best.json): the one place that writes, reads, checks and uses it.

A result is self-contained: the gait file's text, the oscillator model, the named parameters
(and the unit genes), the settle period and episode it was scored on, its metrics over the
training and the validation episode, the seed and the gaitgen version. `read_result` refuses a
file that is not one, and parameters outside the gait's ranges (they would be clamped
silently otherwise); `Result` turns it into what replay, race, export and the experiments run.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from gaitgen import __version__
from gaitgen.control.gait import GaitController, command_chunks, gait_controller
from gaitgen.control.timeline import EpisodeConfig
from gaitgen.cpg.base import Oscillator
from gaitgen.errors import UsageError
from gaitgen.gaits import Gait, Genome, offsets, parse_gait
from gaitgen.robots import DEFAULT_ROBOT, RobotModel, load, robot_names
from gaitgen.sim.task import Task
from gaitgen.storage import atomic_write

RESULT_FORMAT = 1
_RANGE_SLACK = 1e-9  # parameters written from genes in [0, 1] round-trip within this


@dataclass(frozen=True)
class Result:
    """A best.json made usable: its gait, oscillator model and unit genes."""

    path: Path
    data: dict[str, Any]
    gait: Gait
    genome: Genome
    genes: np.ndarray  # (n,) unit genes

    @property
    def robot(self) -> RobotModel:
        """The robot this result was evolved for (its file names it)."""
        return load(recorded_robot(self.data))

    @property
    def oscillator(self) -> str:
        return self.genome.kind

    kind = "result"  # a trained policy's stand-in (`envs.policy.PolicyResult`) says "policy"

    @property
    def name(self) -> str:
        return file_name(self.path, "best")

    @property
    def settle_s(self) -> float:
        return float(self.data.get("settle_s", EpisodeConfig.settle_s))

    @property
    def closed_loop(self) -> bool:
        """Whether its controller reads the sensors (a feedback gait, a trained policy), so every path
        closes the loop with it; else its commands are made ahead."""
        return self.gait.closed_loop

    @property
    def tau(self) -> float:
        return float(self.data["parameters"]["tau"])

    def episode(self, seconds: float, command=None) -> EpisodeConfig:
        """The timeline of a run of this gait (`gait_episode`)."""
        return gait_episode(self.gait, self.settle_s, seconds, command, f"result {self.name}")

    @property
    def walk_command(self) -> tuple[float, float, float] | None:
        """A walk engine's default command (its [command] default): what the checks that walk one way
        (robustness, transfer, race) command it; None for any other gait."""
        return None if self.gait.command is None else tuple(self.gait.command.default)

    def cpg(self) -> Oscillator:
        """A fresh CPG of this gait (population 1)."""
        return self.genome.cpg(self.genes[None])

    def task(self, robot: RobotModel) -> Task:
        return Task.for_gait(robot, self.gait)

    def joint_ids(self, robot: RobotModel) -> np.ndarray:
        return robot.joint_ids(self.gait.joints)

    def controller(self, robot: RobotModel, config: EpisodeConfig, rows: int = 1) -> GaitController:
        """This result's gait as a `Controller` of `rows` robots on the timeline `config` (its tau
        schedule unless `config` has its own): what every path that runs a result drives."""
        return gait_controller(robot, self.gait, self.genome, np.tile(self.genes, (rows, 1)), config.for_gait(self.gait))

    def commands(self, robot: RobotModel, config: EpisodeConfig) -> np.ndarray:
        """Servo commands (ticks, nu) of this open-loop gait, shaped exactly as in evaluation (the gait's tau
        schedule unless `config` has its own)."""
        if self.gait.closed_loop:
            raise UsageError(f"result file {self.path}: gait {self.gait.name} has feedback, so its commands depend "
                             "on the sensors and cannot be computed ahead (replay it instead)")
        config = config.for_gait(self.gait)
        return np.concatenate(list(command_chunks(robot, self.controller(robot, config), config)), axis=1)[0]


def file_name(path: Path, generic: str) -> str:
    """What a result or policy file is called: its stem, or its folder's name for the generic one
    (`runs/frontal-1/best.json` is `frontal-1`)."""
    return path.stem if path.stem != generic else path.parent.name


def gait_episode(gait: Gait, settle_s: float, seconds: float, command=None, name: str = "") -> EpisodeConfig:
    """The timeline of a run of `gait`: its settle, then `seconds` (on its [sprint] tau schedule, if any; a
    walk engine on its validation schedule, or on one `command` (vx, vy, yaw) throughout)."""
    config = EpisodeConfig(episode_s=seconds, settle_s=settle_s)
    if command is not None:
        if gait.command is None:
            raise UsageError(f"{name}: gait {gait.name} is not a walk engine: it takes no command")
        config = dataclasses.replace(config, commands=((0.0, *(float(v) for v in gait.command.check(command))),))
    return config.for_gait(gait)


def result_data(*, robot: RobotModel, gait: Gait, genome: Genome, genes: np.ndarray, run: dict[str, Any], generation: int,
                metrics: dict[str, Any], validation: dict[str, Any], episode: EpisodeConfig,
                validation_s: float, holdout: dict[str, Any] | None = None, trials: dict[str, Any] | None = None,
                long: dict[str, Any] | None = None, stops: dict[str, Any] | None = None) -> dict[str, Any]:
    """The JSON of a result; `run` holds the run's settings (optimizer, seed, population); `holdout`
    the champion's score in held-out worlds, when it was chosen there; `trials` what it did from
    perturbed starts over the validation episode, `long` over the long episode, `stops` its stop
    check, where its gait asks for one (`evolve/champion.py`)."""
    params = {name: float(column[0]) for name, column in genome.decode(np.asarray(genes)[None]).items()}
    resolved = offsets(gait, {k: np.array([v]) for k, v in params.items()})
    return {
        "format": RESULT_FORMAT,
        "gaitgen_version": __version__,
        "versions": versions(),
        "robot": robot.biped.name,
        **({"robot_digest": robot.biped.digest} if robot.biped.digest else {}),
        **({"robot_file": robot.key} if robot.key and robot.key not in robot_names() else {}),
        "gait": {"name": gait.name, "toml": gait.source},
        "oscillator": genome.kind,
        **run,
        "generation": generation,
        "parameters": params,
        "offsets": {joint: float(v[0]) for joint, v in resolved.items()},
        "genes": [float(g) for g in genes],
        "fitness": metrics["fitness"],
        "episode_s": episode.episode_s,
        "settle_s": episode.settle_s,
        "metrics": metrics,
        "validation": {"episode_s": validation_s, **validation, **({"trials": trials} if trials else {})},
        **({"long_episode": long} if long else {}),
        **({"stops": stops} if stops else {}),
        **({"holdout": holdout} if holdout else {}),
    }


def versions() -> dict[str, str]:
    """The versions a result was made with: the same seed gives the same file only with these."""
    return {"gaitgen": __version__, "mujoco": mujoco.__version__, "numpy": np.__version__}


def write_result(path: Path, data: dict[str, Any]) -> None:
    atomic_write(path, (json.dumps(data, indent=2) + "\n").encode())


def shipped_results() -> dict[str, Any]:
    """Evolved results that ship with gaitgen (src/gaitgen/gaits/results/NAME.json), by name."""
    folder = resources.files("gaitgen.gaits") / "results"
    if not folder.is_dir():
        return {}
    return {p.name.removesuffix(".json"): p for p in folder.iterdir() if p.name.endswith(".json")}


def locate(path: Path | str) -> Path:
    """A result file's path, or a shipped result's by its name (`gaitgen replay frontal`)."""
    path = Path(path)
    if path.exists() or path.suffix == ".json":
        return path
    shipped = shipped_results()
    if str(path) in shipped:
        return Path(str(shipped[str(path)]))
    names = ", ".join(sorted(shipped)) or "none"
    raise UsageError(f"result file {path} not found, nor a shipped result of that name (shipped: {names})")


def read_json(path: Path) -> dict[str, Any]:
    """A best.json's fields, checked: readable, of this format, with the fields a replay needs."""
    path = locate(path)
    if not path.is_file():
        raise UsageError(f"result file {path} not found")
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise UsageError(f"result file {path} is not valid JSON ({error})") from None
    if isinstance(data, dict) and "policy_format" in data:
        raise UsageError(f"{path} is a trained policy, not a result: replay, robustness and transfer run one")
    if not isinstance(data, dict) or data.get("format") != RESULT_FORMAT:
        raise UsageError(f"result file {path} is not a gaitgen result of format {RESULT_FORMAT}")
    for field in ("gait", "oscillator", "parameters"):
        if field not in data:
            raise UsageError(f"result file {path} lacks the field {field!r}")
    return data


def recorded_robot(data: dict[str, Any]) -> str:
    """The robot a result names: a shipped robot's name, or the path of the role map it was evolved with."""
    return data.get("robot_file") or data.get("robot", DEFAULT_ROBOT)


def checked_robot(path: Path, data: dict[str, Any], wanted: str | None) -> RobotModel:
    """The result's robot, loaded; refused if it is not `wanted` (a --robot), or if its file changed since."""
    named, key = data.get("robot", DEFAULT_ROBOT), recorded_robot(data)
    if wanted is not None:
        given = load(wanted)
        if given.biped.name != named:
            raise UsageError(f"result file {path} is for robot {named}, not {given.biped.name}")
        robot = given
    elif key in robot_names() or Path(key).is_file():
        robot = load(key)
    else:
        raise UsageError(f"result file {path} is for robot {named!r}, which gaitgen does not know (known: "
                         f"{', '.join(robot_names())}; give its role map with --robot PATH)")
    digest = data.get("robot_digest")
    if digest and digest != robot.biped.digest:
        raise UsageError(f"result file {path} was evolved on another version of robot {named}'s file "
                         f"(digest {digest[:12]}, this one {robot.biped.digest[:12]})")
    return robot


def is_policy(path: Path) -> bool:
    """Whether `path` is a trained policy's file (a JSON object with `policy_format`, `envs.policy`),
    not a result: told apart here, where reading it needs no Gymnasium."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return False
    return isinstance(data, dict) and "policy_format" in data


def read_result(path: Path | str, robot: str | None = None) -> Result:
    """A result file (or a shipped result's name), checked against its robot (the one it names; if
    `robot` is given, it must be that one) and its own gait, ready to run."""
    path = locate(path)
    data = read_json(path)
    robot = checked_robot(path, data, robot)
    gait_field = data["gait"]
    if not isinstance(gait_field, dict) or "toml" not in gait_field:
        raise UsageError(f"result file {path}: field 'gait' must hold the gait's TOML text")
    gait = parse_gait(gait_field["toml"], f"{gait_field.get('name', '?')} (in {path})", robot)
    try:
        genome = Genome.of(gait, data["oscillator"])
        params = data["parameters"]
        if not isinstance(params, dict) or not all(isinstance(v, (int, float)) for v in params.values()):
            raise UsageError("field 'parameters' must map names to numbers")
        genes = genome.codec.encode(params)
    except UsageError as error:
        raise UsageError(f"result file {path}: {error}") from None
    for gene, value in zip(genome.codec.genes, genes):
        if not -_RANGE_SLACK <= value <= 1 + _RANGE_SLACK:
            raise UsageError(f"result file {path}: parameters.{gene.name} = {params[gene.name]:g} is outside the "
                             f"gait's range [{gene.low:g}, {gene.high:g}]")
    return Result(path, data, gait, genome, np.clip(genes, 0.0, 1.0))
