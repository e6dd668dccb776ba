"""The benchmark scripts still run against the current package: nothing imports them, so an API
change leaves them stale unless a test starts every one of them."""

from __future__ import annotations

import json
import math
import re
import runpy
import subprocess
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).parents[1] / "benchmarks"
SCRIPTS = sorted(BENCHMARKS.glob("*.py"))
# Scripts with no argument parser: `--help` would run the whole study (minutes), so only their imports are checked.
NO_HELP: set[str] = set()
TIMEOUT_S = 60
ROW = re.compile(r"^\| ([\d.]+) \| (\w+) \| (-?[\d.]+) \| ([\d.]+) \| ([+-][\d.]+) \| (no|at [\d.]+ s) \|$")


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], check=False, capture_output=True, text=True,
                          timeout=TIMEOUT_S, cwd=BENCHMARKS.parent)


def test_there_are_scripts_and_the_exceptions_exist() -> None:
    names = {p.name for p in SCRIPTS}
    assert {"ray_vs_local.py", "transfer.py"} <= names
    assert NO_HELP <= names, "a script in NO_HELP is gone: drop it from the list"


@pytest.mark.parametrize("script", [p for p in SCRIPTS if p.name not in NO_HELP], ids=lambda p: p.name)
def test_script_help_exits_0(script: Path) -> None:
    """--help imports everything the script needs (without Ray starting: ray_vs_local imports it lazily)."""
    done = run(str(script), "--help")
    assert done.returncode == 0, done.stderr
    assert "usage:" in done.stdout


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_script_imports(script: Path) -> None:
    """Its module-level imports resolve (run_path with another run name: main() does not start)."""
    done = run("-c", f"import runpy; runpy.run_path({str(script)!r}, run_name='benchmark')")
    assert done.returncode == 0, done.stderr


def test_transfer_quick_prints_a_row_of_figures_per_setting() -> None:
    settings = runpy.run_path(str(BENCHMARKS / "transfer.py"), run_name="benchmark")["SETTINGS"]
    done = run(str(BENCHMARKS / "transfer.py"), "--quick")
    assert done.returncode == 0, done.stderr
    lines = done.stdout.strip().splitlines()
    assert lines[0].startswith("| step (ms) | integrator | speed (m/s) |")
    rows = [ROW.match(line) for line in lines[2:]]
    assert all(rows), done.stdout
    assert [(float(m[1]) / 1e3, m[2]) for m in rows] == [(pytest.approx(s), i) for s, i in settings]
    assert all(math.isfinite(float(m[k])) for m in rows for k in (3, 4, 5))
    assert float(rows[0][3]) > 0.1 and rows[0][6] == "no", "the test walk walks at the 5 ms baseline"


def test_foot_clearance_finds_the_high_stepping_open_loop_walk_lifting_its_feet_higher() -> None:
    """The open-loop frontal walk swings its soles about twice as high (27 mm) as the walk engine at
    (0.2, 0, 0) (12 mm): the benchmark tells a high step from a low one. A bad command exits 2."""
    done = run("benchmarks/foot_clearance.py", "frontal", "walk", "--seconds", "6", "--skip", "2", "--json")
    assert done.returncode == 0, done.stderr
    high, engine = json.loads(done.stdout)["rows"]
    assert not high["fell"] and not engine["fell"] and engine["command"] == [0.2, 0.0, 0.0]
    assert set(high["centre_p95_mm"]) == {"l_ankle_sole", "r_ankle_sole"}
    assert min(high["centre_p95_mm"].values()) > 1.5 * max(engine["centre_p95_mm"].values()) > 0
    bad = run("benchmarks/foot_clearance.py", "walk", "--command", "0.1,0")
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "--command" in bad.stderr
