"""Reproducible figures: the pinned versions are the installed ones, and every shipped result replays
to what it recorded when it was evolved.

The tolerance: a shipped result's replay over its validation episode gives its recorded validation
within REL (relative, speed and distance) and the same fall, on the machine and build of
docs/results.md with the versions of constraints.txt it is bit for bit the same; REL leaves room for
another CPU's floating point, where a walk that survives perturbed starts drifts a little but does not fall.
"""

from __future__ import annotations

import json
from importlib import metadata
from pathlib import Path

import pytest

from gaitgen.cli import main
from gaitgen.results import read_result, shipped_results, versions

ROOT = Path(__file__).resolve().parents[1]
NAMES = sorted(shipped_results())
REL = 0.03


def pins() -> dict[str, str]:
    lines = (ROOT / "constraints.txt").read_text().splitlines()
    return {name.lower(): version for name, _, version in
            (line.partition("==") for line in lines if "==" in line and not line.startswith("#"))}


def test_the_installed_versions_are_the_pinned_ones() -> None:
    pinned = pins()
    for package in ("mujoco", "numpy", "cma", "scipy", "matplotlib", "jsonschema"):
        assert metadata.version(package) == pinned[package], package
    assert versions()["mujoco"] == pinned["mujoco"] and versions()["numpy"] == pinned["numpy"]


@pytest.mark.parametrize("name", NAMES)
def test_a_shipped_result_replays_to_its_recorded_validation(name: str, capsys) -> None:
    result = read_result(name)
    recorded, pinned = result.data["validation"], pins()
    assert result.data["versions"]["mujoco"] == pinned["mujoco"] and result.data["versions"]["numpy"] == pinned["numpy"]
    assert recorded["trials"]["survived"] == recorded["trials"]["trials"] >= 4
    assert result.data["long_episode"]["fell"] is False and result.data["long_episode"]["episode_s"] >= 120
    assert main(["replay", name, "--seconds", f"{recorded['episode_s']:g}", "--json"]) == 0
    replayed = json.loads(capsys.readouterr().out)
    assert replayed["fell"] is recorded["fell"] is False
    keys = ("speed_mps", "distance_m") if not result.gait.turn else ("yaw_rate_rps", "heading_change_rad")
    keys += ("fitness",) if result.gait.command is not None else ()  # a walk engine: its tracking of the schedule
    for key in keys:
        assert replayed[key] == pytest.approx(recorded[key], rel=REL), key


@pytest.mark.parametrize("name", ["frontal", "frontal-feedback", "walk"])
def test_a_shipped_result_survives_20_perturbed_starts(name: str, capsys) -> None:
    assert main(["replay", name, "--trials", "20", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["trials"] == out["survived"] == 20, out


@pytest.mark.parametrize("name", ["frontal", "turn-left"])
def test_a_shipped_result_walks_300_s(name: str, capsys) -> None:
    assert main(["replay", name, "--seconds", "300", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["fell"] is False and out["standing_s"] == 300.0
