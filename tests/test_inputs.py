"""What a user types, checked before anything runs: numbers finite and within a stated maximum,
files readable, output that goes on being text when it is piped or nested."""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gaitgen.cli import build_parser, main
from gaitgen.cli.support import print_pairs
from gaitgen.control.blocks import SpeedMap
from gaitgen.drive.schedule import read_schedule
from gaitgen.errors import UsageError
from gaitgen.options import MAX_SECONDS, number

ROOT = Path(__file__).resolve().parents[1]


def _refused(capsys, *argv: str) -> str:
    assert main(list(argv)) == 2
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert captured.out == "" and len(err.splitlines()) == 1, err
    return err


@pytest.mark.parametrize("argv, needles", [
    (["replay", "frontal", "--seconds", "nan"], ["--seconds must be a finite number in (0, 3600]", "got nan"]),
    (["replay", "frontal", "--seconds", "1e9"], ["--seconds must be <= 3600"]),
    (["race", "frontal", "keyframe-walk", "--seconds", "inf"], ["--seconds must be a finite number"]),
    (["stand", "--seconds=-inf"], ["--seconds must be a finite number"]),
    (["transfer", "frontal", "--engine", "pybullet", "--seconds", "nan"], ["--seconds must be a finite number"]),
    (["naoqi-sim", "--seconds", "nan"], ["--seconds must be a finite number"]),
    (["deploy", "frontal", "--dry-run", "--timeout", "inf"], ["--timeout must be a finite number in (0, 60]"]),
    (["drive", "0:forward", "--seconds", "1e9"], ["--seconds must be <= 3600"]),
    (["drive", "0:forward 1e9:stop"], ["schedule: '1e9:stop': time must be < 3600"]),
    (["drive", "0:forward nan:stop"], ["time must be a finite number"]),
    (["export", "frontal", "--motion", "{tmp}/a.motion", "--step-ms", "nan"], ["--step-ms must be a finite number"]),
    (["evolve", "frontal", "--generations", "10000000"], ["--generations must be <= 10000"]),
    (["evolve", "frontal", "--seed", "4294967296"], ["--seed must be <= 2147483647"]),
    (["evolve", "frontal", "--episode", "nan"], ["--episode must be a finite number in (0, 600]"]),
    (["experiment", "coupling", "--grid", "1000"], ["--grid must be <= 21"]),
    (["experiment", "oscillator", "--dt", "1e-9"], ["--dt must be >= 0.001"]),
    (["experiment", "sprint", "--hold", "inf"], ["--hold must be a finite number"]),
    (["experiment", "seeds", "--validate", "1e300"], ["--validate must be <= 3600"]),
])
def test_non_finite_and_huge_numbers_are_refused_naming_the_option_and_its_bounds(tmp_path: Path, capsys, argv,
                                                                                  needles) -> None:
    err = _refused(capsys, *[a.format(tmp=tmp_path) for a in argv])
    for needle in needles:
        assert needle in err, err
    assert not list(tmp_path.iterdir())


def test_an_infinite_validation_leaves_no_run_directory_behind(tmp_path: Path, capsys) -> None:
    err = _refused(capsys, "evolve", "frontal", "--validate", "inf", "--out", str(tmp_path / "run"))
    assert "--validate must be a finite number in (0, 3600]" in err
    assert not (tmp_path / "run").exists()


def test_robustness_with_nan_seconds_writes_nothing(tmp_path: Path, capsys) -> None:
    err = _refused(capsys, "robustness", "frontal", "--seconds", "nan", "--out", str(tmp_path / "suite"))
    assert "--seconds must be a finite number" in err
    assert not (tmp_path / "suite").exists()


def test_a_schedule_file_time_out_of_range_is_refused_naming_the_segment(tmp_path: Path, capsys) -> None:
    path = tmp_path / "drive.toml"
    path.write_text("[[segment]]\nat = 0\ncommand = 'forward'\n\n[[segment]]\nat = 1e9\ncommand = 'stop'\n")
    err = _refused(capsys, "drive", str(path))
    assert f"schedule file {path}: segment[1].at must be < {MAX_SECONDS:g}" in err, err


def _subcommands(parser: argparse.ArgumentParser, path: str = "gaitgen"):
    yield path, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _subcommands(sub, f"{path} {name}")


def _is_number(kind) -> bool:
    return getattr(kind, "__qualname__", "") == "number.<locals>.parse"


def test_every_number_option_of_every_command_goes_through_the_one_rule() -> None:
    """A plain type=float (or int) would let NaN, inf and 1e300 through again."""
    checked = 0
    for path, parser in _subcommands(build_parser()):
        for action in parser._actions:
            assert action.type not in (int, float), f"{path} {action.dest}: type={action.type.__name__}, use gaitgen.options"
            if not _is_number(action.type):
                continue
            for text in ("nan", "inf", "-inf", "1e300"):
                with pytest.raises(argparse.ArgumentTypeError, match=f"^{action.option_strings[0]} must be"):
                    action.type(text)
            checked += 1
    assert checked > 50


def test_a_number_option_without_a_maximum_is_a_programming_error() -> None:
    with pytest.raises(ValueError, match="--nowhere needs a maximum"):
        number(float, "--nowhere", 0)


def test_a_gait_file_that_is_not_utf8_is_one_line(tmp_path: Path, capsys) -> None:
    path = tmp_path / "mine.toml"
    path.write_bytes(b"\xff\xfename = 'x'\n")
    for argv in (["gaits", "check", str(path)], ["evolve", str(path), "--out", str(tmp_path / "run")]):
        err = _refused(capsys, *argv)
        assert f"gait file {path}: cannot read it" in err and "UnicodeDecodeError" in err, err
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("argv", [
    ["gaits", "list"],
    ["deploy", "frontal", "--url", "tcp://127.0.0.1:9", "--dry-run"],
])
def test_a_reader_that_goes_away_gets_no_traceback(argv) -> None:
    """`gaitgen ... | head -1`: the pipe is closed here before the command writes its first line."""
    env = {**os.environ, "MUJOCO_GL": "egl"}
    proc = subprocess.Popen([sys.executable, "-m", "gaitgen.cli", *argv], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, cwd=ROOT, env=env)
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 1
    assert err == "", err


FORWARD = SpeedMap("forward", "posture", np.array([0.2, 0.6, 1.0]), np.array([0.0514, 0.2, 0.4636]))


def test_a_refused_speed_names_bounds_that_are_themselves_taken(capsys) -> None:
    with pytest.raises(UsageError) as refused:
        FORWARD.scale(5.0)
    words = str(refused.value).split()
    low, high = float(words[-4]), float(words[-2])
    assert (low, high) == (0.052, 0.463), refused.value
    FORWARD.scale(low)
    FORWARD.scale(high)

    from gaitgen.cli.drive import _human

    _human({"seconds": 8.0, "fell": False, "fall_time_s": None, "segments": [],
            "speed_ranges": {"forward": list(FORWARD.range)}, "speed_knobs": {"forward": "posture"},
            "speed_units": {"forward": "m/s"}})
    assert "forward: shipped speed range 0.052 to 0.463 m/s" in capsys.readouterr().out


@pytest.mark.parametrize("schedule, needle", [
    ("0:forward 0.2:stop", "forward at 0 s lasts 0.2 s, less than its switch takes (0.5 s"),
    ("0:forward 5:stop 5.5:left", "stop at 5 s lasts 0.5 s, less than its switch takes (1 s"),
    ("0:forward 5:left 6:stop", "left at 5 s lasts 1 s, less than its switch takes (1.5 s: a change of gait"),
    ("0:forward 4:forward@0.3 4.5:stop", "forward@0.3 at 4 s lasts 0.5 s, less than its switch takes (1 s"),
])
def test_a_segment_shorter_than_its_switch_is_refused_naming_it(tmp_path: Path, capsys, schedule, needle) -> None:
    plot = tmp_path / "drive.png"
    err = _refused(capsys, "drive", schedule, "--plot", str(plot))
    assert needle in err, err
    assert not plot.exists()


def test_segments_as_long_as_their_switches_are_taken() -> None:
    assert len(read_schedule("0:forward 0.5:stop 3:left 3.5:right 6.5:right@0.1 7.5:stop")) == 6


def test_human_output_of_a_list_of_tables_is_text_not_python(capsys) -> None:
    print_pairs({"schedule": [{"at": 0.0, "command": "forward", "speed": None}], "empty": {}, "seconds": 10})
    out = capsys.readouterr().out
    assert "{" not in out and "'" not in out and "None" not in out, out
    assert "schedule[0]  at 0, command forward, speed —" in out
    assert main(["deploy", "--schedule", "0:forward 4:stop", "--url", "tcp://127.0.0.1:9", "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "{" not in out and "'" not in out and "schedule[1]" in out, out


def test_the_seeds_experiment_writes_its_plot(tmp_path: Path, capsys) -> None:
    out = tmp_path / "seeds"
    argv = ["experiment", "seeds", "--runs", "1", "--generations", "1", "--episode", "0.3", "--validate", "0.3",
            "--workers", "1", "--out", str(out), "--json"]
    assert main(argv) == 0
    capsys.readouterr()
    assert (out / "seeds.png").stat().st_size > 10_000 and (out / "seeds.csv").is_file()


def test_a_robustness_directory_reports_as_one_with_its_push_plot(tmp_path: Path, capsys) -> None:
    from gaitgen.plotting import pyplot, save_png

    fig, ax = pyplot().subplots()
    ax.plot([0, 1])
    save_png(fig, tmp_path / "push.png")
    suite = {"name": "frontal", "gait": "frontal", "seconds": 10.0, "survived": 3, "total": 5,
             "nominal_distance_m": 4.2, "max_bump_m": 0.01, "max_push_Ns": {"front": 2.0},
             "max_slope_deg": {"up": 3.0, "down": 2.0, "side": 1.0}, "friction_range": [0.5, 1.5],
             "mass_range": [0.9, 1.1], "servo_gain_range": [0.8, 1.2], "max_delay_ms": 20.0}
    (tmp_path / "robustness.json").write_text(json.dumps(suite))
    (tmp_path / "cases.csv").write_text("name,fell\nnominal,False\n")
    assert main(["report", str(tmp_path), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert (s["kind"], s["images"], s["title"]) == ("robustness", 1, f"gaitgen robustness {tmp_path.name}: frontal")
    assert main(["report", str(tmp_path)]) == 0
    assert "(robustness: 1 image, 0 videos" in capsys.readouterr().out


def test_replay_runs_a_result_without_the_rl_extra_and_names_it_for_a_policy(tmp_path: Path) -> None:
    """The README's first command installs no Gymnasium: replaying a result must not import it, and
    a policy file (which needs it) is refused in one line naming the extra, exit 2."""
    blocked = "import sys; sys.modules['gymnasium'] = None; from gaitgen.cli import main; sys.exit(main(sys.argv[1:]))"
    walked = subprocess.run([sys.executable, "-c", blocked, "replay", "frontal", "--seconds", "1", "--json"],
                            capture_output=True, text=True)
    assert walked.returncode == 0, walked.stderr
    assert json.loads(walked.stdout)["fell"] is False
    policy = tmp_path / "policy.json"
    policy.write_text(json.dumps({"policy_format": 1}))
    refused = subprocess.run([sys.executable, "-c", blocked, "replay", str(policy)], capture_output=True, text=True)
    assert refused.returncode == 2 and "pip install 'gaitgen[rl]'" in refused.stderr
    assert len(refused.stderr.strip().splitlines()) == 1, refused.stderr
