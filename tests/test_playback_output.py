"""What replays and races write for people: the per-tick CSV, checked output paths, drawn labels."""

import csv
import json
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from gaitgen.cli import main
from gaitgen.playback.race import load_lane, race
from gaitgen.playback.race_media import video_frames
from gaitgen.playback.replay import replay_commands, tick_table
from gaitgen.results import read_result
from gaitgen.sim.render import draw_text, frames

WALK = Path(__file__).parent / "data" / "frontal-walk.json"
KEYFRAME_WALK = resources.files("gaitgen.gaits") / "keyframe-walk.motion"


def test_replay_csv_has_a_row_a_tick_and_ends_where_the_metrics_do(tmp_path, capsys):
    path = tmp_path / "walk.csv"
    assert main(["replay", str(WALK), "--seconds", "2", "--csv", str(path), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    with path.open() as file:
        rows = list(csv.reader(file))
    header, values = rows[0], np.array(rows[1:], dtype=float)
    joints = read_result(WALK).gait.joints
    assert header == ["t_s", "x_m", "y_m", "z_m", "yaw_rad", "roll_rad", "pitch_rad"] + [
        f"{joint}_{kind}_rad" for joint in joints for kind in ("command", "angle")]
    settle = read_result(WALK).settle_s
    assert not summary["fell"] and summary["csv_rows"] == len(values) == round((settle + 2) / 0.01)
    np.testing.assert_allclose(np.diff(values[:, 0]), 0.01, atol=1e-9)
    assert values[0, 0] == pytest.approx(0.01 - settle) and values[-1, 0] == pytest.approx(2.0)
    assert values[-1, 1] == pytest.approx(summary["distance_m"], abs=1e-8)  # frontal: target +x, start x = 0
    assert values[-1, 4] - values[0, 4] == pytest.approx(summary["heading_change_rad"], abs=1e-3)
    roll, pitch = values[:, 5], values[:, 6]  # the fast test walk leans into its walk (pitch > 0: forward)
    assert (np.abs(roll) < 0.3).all() and 0.0 < pitch.mean() < 0.6 and np.ptp(pitch) > 0.01
    assert not list(tmp_path.glob(".*partial*"))


def test_a_gait_with_feedback_tabulates_the_commands_its_loop_sent(tmp_path, capsys):
    """frontal-robust's commands depend on its readings: the table records them as they were sent, and
    the run is the plain replay's, number for number."""
    path = tmp_path / "robust.csv"
    assert main(["replay", "frontal-robust", "--seconds", "2", "--csv", str(path), "--json"]) == 0
    tabled = json.loads(capsys.readouterr().out)
    assert main(["replay", "frontal-robust", "--seconds", "2", "--json"]) == 0
    plain = json.loads(capsys.readouterr().out)
    assert tabled["distance_m"] == plain["distance_m"] and tabled["fitness"] == plain["fitness"]
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    header = path.read_text().splitlines()[0].split(",")
    assert len(data) == tabled["csv_rows"] and data[-1, 1] == pytest.approx(plain["distance_m"], abs=1e-8)
    knee = data[:, header.index("left_knee_command_rad")]  # named as the gait file names it
    assert np.ptp(knee) > 0.1 and data[data[:, 0] > 1.0, 6].mean() > 0.2  # it swings, crouched and leaning forward
    low, median, high = plain["torso_pitch_deg"]  # the summary's lean: the table's pitch after the settle
    after = np.degrees(data[data[:, 0] > 0.0, 6])
    assert low < median < high and median == pytest.approx(np.median(after), abs=0.5) and median > 10


def test_the_csv_stops_at_the_fall():
    result = read_result(WALK)
    metrics, traj, commands = replay_commands(result, 1.0)
    fall = traj.settle_steps + 61  # mid-tick (2 steps a tick): the tick's last recorded state is the fall's
    traj.qpos[0, fall + 1 :] = np.nan
    columns, data = tick_table(result, traj, commands)
    assert len(data) == fall // 2 + 1
    assert data[-1, 0] == pytest.approx((fall + 1 - traj.settle_steps) * traj.timestep)
    assert data[-1, 1] == traj.qpos[0, fall, 0]
    assert np.isfinite(data).all() and len(columns) == data.shape[1]


@pytest.mark.parametrize("argv, words", [
    (["replay", str(WALK), "--video", "{tmp}/walk.avi"], "--video must end in .mp4"),
    (["replay", str(WALK), "--csv", "{tmp}/walk.txt"], "--csv must end in .csv"),
    (["replay", str(WALK), "--csv", "{tmp}/no/dir/walk.csv"], "does not exist"),
    (["race", str(WALK), "--video", "{tmp}/race.avi"], "--video must end in .mp4"),
])
def test_bad_output_paths_stop_before_anything_runs(argv, words, tmp_path, capsys, monkeypatch):
    def no_simulation(*args, **kwargs):
        raise AssertionError("simulated despite a bad output path")

    monkeypatch.setattr("gaitgen.sim.evaluate.Evaluator.trajectories", no_simulation)
    monkeypatch.setattr("gaitgen.playback.race.race", no_simulation)
    assert main([a.format(tmp=tmp_path) for a in argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err
    assert not list(tmp_path.iterdir())


def test_draw_text_writes_on_a_copy():
    blank = np.zeros((60, 200, 3), dtype=np.uint8)
    drawn = draw_text(blank, [(5, 5, "t = 1.00 s"), (100, 55, "walk\n0.52 m")], anchor="la")
    assert drawn.shape == blank.shape and drawn.dtype == np.uint8
    assert not blank.any() and (drawn == 255).all(axis=2).sum() > 20


def test_race_frames_carry_names_and_a_clock(robot):
    lanes = [load_lane(robot, WALK, 0.2), load_lane(robot, Path(str(KEYFRAME_WALK)), 0.2)]
    result = race(robot, lanes, 0.2, keep_frames=True)
    labelled = next(iter(video_frames(result, labels=True)))
    plain = next(iter(video_frames(result, labels=False)))
    changed = (labelled != plain).any(axis=2)
    assert changed[:30, :120].mean() > 0.2  # the clock, top left
    assert 0.01 < changed.mean() < 0.15  # and the lanes' labels, not the whole picture


def test_filmstrip_frames_carry_their_time(robot, tmp_path):
    import imageio.v3 as iio

    from gaitgen.experiments.frontal_study import FILMSTRIP_FRAMES, FILMSTRIP_PERIODS, _filmstrip
    from gaitgen.playback.tracking import track

    result = read_result(WALK)
    tracking = track(result, 1.0)
    _filmstrip(tmp_path / "filmstrip.png", result, tracking)
    strip = iio.imread(tmp_path / "filmstrip.png")[:, :, :3]
    assert strip.shape == (400, 320 * FILMSTRIP_FRAMES, 3)
    first_pick = max(tracking.last_standing - round(FILMSTRIP_PERIODS * 2 * np.pi * result.tau / 0.01), 0)
    plain = next(iter(frames(robot, tracking.qpos[[first_pick]], width=320, height=400)))
    changed = (strip[:, :320] != plain).any(axis=2)
    assert changed[:25, :110].mean() > 0.2 and changed[60:].sum() == 0  # a timestamp, and only that
