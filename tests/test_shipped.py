"""The evolved results shipped with gaitgen: found by name, valid, and they walk."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from gaitgen.cli import main
from gaitgen.results import read_result, shipped_results

NAMES = sorted(shipped_results())
SCRIPT = (Path(__file__).resolve().parents[1] / "scripts" / "ship-results.sh").read_text()
# scripts/ship-results.sh's seed (21) and its SEED_OF exceptions ([t1:frontal]=1 ships as t1-frontal)
SEED_OF = {k.replace(":", "-"): int(v) for k, v in re.findall(r"\[([\w:-]+)\]=(\d+)", SCRIPT.split("SEED_OF=", 1)[1].splitlines()[0])}


def test_the_shipped_results_cover_the_main_gaits() -> None:
    assert {"frontal", "frontal-feedback", "frontal-robust", "lateral-left", "lateral-right", "turn-left",
            "turn-right"} <= set(NAMES)


@pytest.mark.parametrize("name", NAMES)
def test_a_shipped_result_is_its_gait_s_and_walks_when_replayed_by_name(name: str, capsys) -> None:
    result = read_result(name)
    robot = result.robot.biped.name
    assert (result.gait.name if robot == "nao-h25" else f"{robot}-{result.gait.name}") == name
    assert result.data["seed"] == SEED_OF.get(name, 21)
    assert result.data["validation"]["fell"] is False
    assert main(["replay", name, "--seconds", "3", "--json"]) == 0
    replayed = json.loads(capsys.readouterr().out)
    assert not replayed["fell"]
    if result.gait.turn:
        assert result.gait.turn * replayed["yaw_rate_rps"] > 0.3
    else:
        assert replayed["distance_m"] > 0.05
