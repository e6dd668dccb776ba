"""The `oscillator` and `coupling` experiments, run through the CLI as a user would."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from gaitgen.cli import main

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> dict:
    assert main(["experiment", *argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def _assert_png(path: Path) -> None:
    assert path.read_bytes()[:8] == PNG_MAGIC
    assert path.stat().st_size > 20_000  # a real figure, not an empty canvas


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open() as file:
        return list(csv.DictReader(file))


def test_oscillator_experiment_measures_amplitude_and_period(tmp_path: Path, capsys) -> None:
    summary = _run(capsys, "oscillator", "--out", str(tmp_path), "--tau", "0.15", "--energy", "0.36")
    assert summary["sqrt_E"] == pytest.approx(0.6)
    assert summary["two_pi_tau"] == pytest.approx(2 * np.pi * 0.15)
    assert summary["amplitude"] == pytest.approx(summary["sqrt_E"], rel=0.01)
    assert summary["period_s"] == pytest.approx(summary["two_pi_tau"], rel=0.01)
    _assert_png(tmp_path / "oscillator.png")
    rows = _rows(tmp_path / "oscillator.csv")
    assert len(rows) == 1000 and {"t_s", "x_start0", "v_start5"} <= rows[0].keys()
    starts = [np.hypot(float(rows[0][f"x_start{k}"]), float(rows[0][f"v_start{k}"])) / 0.6 for k in range(6)]
    assert min(starts) < 0.5 and max(starts) > 1.5  # starts inside and outside the cycle


def test_coupling_experiment_locks_in_phase_anti_phase_and_a_quarter_apart(tmp_path: Path, capsys) -> None:
    summary = _run(capsys, "coupling", "--out", str(tmp_path))
    assert abs(summary["b_positive_rad"] - 0.0) < 0.05
    assert abs(summary["b_negative_rad"] - np.pi) < 0.05
    assert abs(summary["quarter_period_rad"] - np.pi / 2) < 0.05
    assert summary["cells"] == 81
    _assert_png(tmp_path / "coupling.png")
    rows = _rows(tmp_path / "coupling.csv")
    assert len(rows) == 81
    cell = next(r for r in rows if float(r["a"]) == 0 and float(r["b"]) == -0.5)
    assert abs(float(cell["abs_phase_lag_rad"]) - np.pi) < 0.05
    assert (tmp_path / "coupling_cases.csv").exists()


@pytest.mark.parametrize(
    "argv, name",
    [
        (["oscillator", "--tau", "-1"], "tau"),
        (["oscillator", "--energy", "0"], "energy"),
        (["coupling", "--alpha", "0"], "alpha"),
        (["coupling", "--grid", "1"], "--grid"),
    ],
)
def test_bad_experiment_options_exit_2_naming_the_option(argv: list[str], name: str, tmp_path: Path, capsys) -> None:
    assert main(["experiment", *argv, "--out", str(tmp_path)]) == 2
    error = capsys.readouterr().err
    assert error.startswith("error: ") and name in error and error.count("\n") == 1
