"""Generation bests validated from t = 0 wait and run together: the same numbers as one at a time."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from gaitgen.cli import main
from gaitgen.evolve.files import read_checkpoint
from gaitgen.evolve.run import RunConfig, evolve, generation_worlds
from gaitgen.results import read_result
from gaitgen.sensing.state import StateSensors, touch_model
from gaitgen.sim.evaluate import Evaluator
from gaitgen.sim.state import Start, initial_states
from gaitgen.sim.worlds import World

# a closed-loop gait: its every validation runs again from t = 0, so it waits for the champion pick
CONFIG = RunConfig(gait="frontal-feedback", population=4, generations=3, episode_s=0.5, validate_s=0.5, workers=1)


def test_rows_that_share_a_model_each_read_their_own_start_before_the_first_tick(robot) -> None:
    model = touch_model(robot)
    sensors = StateSensors(robot, model)
    state = initial_states(robot, 3, [None, Start(1e-2, (1,)), Start(1e-2, (2,))])
    together = sensors.at_rest([model] * 3, state)
    alone = np.array([sensors.at_rest([model], state[k : k + 1])[0] for k in range(3)])
    assert np.array_equal(together, alone)
    assert not np.array_equal(together[1], together[2])  # the starts differ, and so do their readings


def test_validations_run_together_give_each_candidate_its_numbers_alone(robot) -> None:
    result = read_result("frontal-feedback")
    evaluator = Evaluator(robot, result.gait, result.oscillator, result.episode(1.0), workers=2)
    try:
        genes = np.stack([result.genes, np.clip(result.genes * 0.95, 0, 1), np.clip(result.genes * 1.05, 0, 1)])
        worlds = [World(start=Start(1e-3, (k,))) for k in range(3)]
        together = evaluator.validate_again(genes, worlds, 2.0)
        for k in range(3):
            assert evaluator.validate_again(genes[k : k + 1], worlds[k : k + 1], 2.0).row(0) == together.row(k)
        evaluator.worlds = (worlds[1],)  # what a generation's validation at once gives
        evaluator(genes)
        assert not evaluator.continues(1, 2.0)  # a closed loop runs again
        assert evaluator.validate(1, 2.0).row(0) == together.row(1)
    finally:
        evaluator.close()


def test_a_run_s_waiting_validations_end_in_its_files_and_survive_an_interrupt(tmp_path: Path, capsys,
                                                                               interrupted) -> None:
    reference = tmp_path / "reference"
    evolve(CONFIG, reference)
    state = read_checkpoint(reference / "checkpoint")
    archive, history = state["archive"], state["history"]
    result = read_result(reference / "best.json")
    evaluator = Evaluator(result.robot, result.gait, result.oscillator, result.episode(CONFIG.episode_s), workers=1)
    try:
        for entry in archive:  # each validation: the entry alone in its generation's first world
            world = generation_worlds(CONFIG, result.gait, entry["generation"])[0]
            alone = evaluator.validate_again(np.array([entry["genes"]]), [world], CONFIG.validate_s).row(0)
            assert entry["validation"] == alone
    finally:
        evaluator.close()
    running = np.maximum.accumulate([a["validation"]["fitness"] for a in archive])
    assert [h["best_validated"] for h in history] == running.tolist()

    out = tmp_path / "run"
    interrupted(CONFIG, out, 2)
    stopped = read_checkpoint(out / "checkpoint")
    assert stopped["archive"][1]["validation"] is None  # generation 1's waits for the next pick
    assert math.isnan(stopped["history"][1]["best_validated"])
    assert main(["evolve", "--out", str(out), "--resume", "--json"]) == 0
    capsys.readouterr()
    assert (out / "best.json").read_text() == (reference / "best.json").read_text()
    fields = ("generation", "genes", "metrics", "validation")  # the checks' caches depend on when picks fell
    assert [{k: a[k] for k in fields} for a in read_checkpoint(out / "checkpoint")["archive"]] == \
        [{k: a[k] for k in fields} for a in archive]
