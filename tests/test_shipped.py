"""The evolved results shipped with gaitgen: found by name, valid, and they walk."""

from __future__ import annotations

import json

import pytest

from gaitgen.cli import main
from gaitgen.results import read_result, shipped_results

NAMES = sorted(shipped_results())


def test_the_shipped_results_cover_the_main_gaits() -> None:
    assert {"frontal", "frontal-feedback", "frontal-robust", "lateral-left", "lateral-right", "turn-left",
            "turn-right"} <= set(NAMES)


@pytest.mark.parametrize("name", NAMES)
def test_a_shipped_result_is_its_gait_s_and_walks_when_replayed_by_name(name: str, capsys) -> None:
    result = read_result(name)
    assert result.gait.name == name and result.data["seed"] == 21  # scripts/ship-results.sh's seed
    assert result.data["validation"]["fell"] is False
    assert main(["replay", name, "--seconds", "3", "--json"]) == 0
    replayed = json.loads(capsys.readouterr().out)
    assert not replayed["fell"]
    if result.gait.turn:
        assert result.gait.turn * replayed["yaw_rate_rps"] > 0.3
    else:
        assert replayed["distance_m"] > 0.05
