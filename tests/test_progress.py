"""Progress of long work on stderr (a video's frames, bench's runs), never on stdout."""

from __future__ import annotations

import functools
import json
from pathlib import Path

from gaitgen import bench
from gaitgen.cli import main
from gaitgen.progress import Steps, counted

WALK = Path(__file__).parent / "data" / "frontal-walk.json"


def test_steps_print_plain_lines_on_stderr_when_it_is_not_a_terminal(capsys) -> None:
    assert list(counted(range(20), "frames", unit="frames")) == list(range(20))
    with Steps("runs", None) as steps:  # a total not known ahead: counts, and the last one at the end
        for _ in range(3):
            steps.advance()
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert captured.out == "" and len(lines) == 11
    assert lines[0].startswith("frames: 2/20 frames (") and lines[9].startswith("frames: 20/20 frames (")
    assert lines[-1].startswith("runs: 3 (")


def test_replay_video_shows_its_frames_on_stderr_and_json_alone_on_stdout(tmp_path, capsys) -> None:
    video = tmp_path / "walk.mp4"
    assert main(["replay", str(WALK), "--seconds", "0.5", "--video", str(video), "--json"]) == 0
    captured = capsys.readouterr()
    summary = json.loads(captured.out)  # stdout: one JSON object, nothing else
    frames = summary["video_frames"]
    assert f"video walk.mp4: {frames}/{frames} frames" in captured.err and video.is_file()


def test_bench_shows_its_runs_on_stderr(monkeypatch, capsys) -> None:
    monkeypatch.setattr(bench, "physics", functools.partial(bench.physics, batch=2, seconds=0.05))
    assert main(["bench", "--physics", "--json"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["batch"] == 2
    assert "bench --physics: 6/6 runs" in captured.err


def test_bench_engine_counts_every_run(robot, capsys) -> None:
    bench.engine(robot, batch=2, seconds=0.1, rounds=1)
    captured = capsys.readouterr()
    assert captured.out == "" and "bench: 8/8 runs" in captured.err  # 4 in the round, 3 closed-loop, memory
