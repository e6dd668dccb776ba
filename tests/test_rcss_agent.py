"""`gaitgen rcss-agent`: the shipped T1 walk in RoboCup 3D's own MuJoCo server, a real server process
(from .venv-rcss, headless, sync mode), against gaitgen's replay of the same seconds."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from gaitgen.cli import main
from gaitgen.rcss.server import free_port

ROOT = Path(__file__).resolve().parents[1]
if not (ROOT / ".venv-rcss" / "bin" / "python").is_file():
    pytest.skip("no .venv-rcss (the server's own venv, mujoco 3.5.0): run scripts/rcss-server-env.sh",
                allow_module_level=True)


def test_the_shipped_t1_walk_covers_most_of_its_replay_in_the_leagues_server(capsys) -> None:
    assert main(["rcss-agent", "t1-frontal", "--spawn", "--seconds", "20", "--json"]) == 0
    run = json.loads(capsys.readouterr().out)
    assert run["robot"] == "t1" and run["cycles"] == 1000  # 20 s of 20 ms cycles, after the settle
    assert not run["fell"] and not run["replay_fell"]
    assert run["replay_distance_m"] > 5.0
    assert run["distance_m"] >= 0.7 * run["replay_distance_m"]  # measured by the server's own torso position


@pytest.mark.parametrize("argv, needle", [
    (["rcss-agent", "frontal", "--spawn"], "does not run"),  # a Nao result
    (["rcss-agent", "t1-frontal", "--spawn", "--port", "60000"], "--port"),
    (["rcss-agent", "t1-frontal", "--port", str(free_port()), "--timeout", "2"], "no rcssservermj"),  # nobody listens
])
def test_what_the_server_cannot_run_is_one_line(capsys, argv, needle) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err, err
