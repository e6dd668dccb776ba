"""Webots .motion files: reading, writing, playing as a controller, and exporting a gait."""

import dataclasses
import json
import shutil
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from gaitgen.cli import main
from gaitgen.control.timeline import EpisodeConfig
from gaitgen.errors import UsageError
from gaitgen.playback.export import gait_motion
from gaitgen.playback.motion import Motion, format_motion, motion_commands, parse_motion, read_motion, write_motion
from gaitgen.playback.race import load_lane, race
from gaitgen.results import locate
from gaitgen.results import read_result as load_result
from gaitgen.sim.engine import Engine
from gaitgen.sim.task import Task

# a walking frontal gait (CMA-ES, 0.19 m/s over 30 s): a result file needs only these fields
WALK = Path(__file__).parent / "data" / "frontal-walk.json"  # the test walk (gaitgen evolve frontal --seed 0)

TEXT = """#WEBOTS_MOTION,V1.0,LHipPitch,LKneePitch,RHipPitch
00:00:000,Pose1,-0.40000,0.70000,*
00:00:500,Pose2,*,1.00000,-0.60000
00:01:000,Pose3,-0.20000,*,*
"""


@pytest.fixture()
def walk_result(tmp_path):
    path = tmp_path / "best.json"
    shutil.copy(WALK, path)
    return path


def test_round_trip_keeps_unchanged_cells(tmp_path):
    motion = parse_motion(TEXT, "t")
    assert motion.joints == ("LHipPitch", "LKneePitch", "RHipPitch")
    assert np.isnan(motion.poses[1, 0]) and np.isnan(motion.poses[0, 2])
    assert format_motion(motion) == TEXT
    write_motion(tmp_path / "m.motion", motion)
    again = read_motion(tmp_path / "m.motion")
    np.testing.assert_array_equal(again.poses, motion.poses)
    np.testing.assert_array_equal(again.times, [0.0, 0.5, 1.0])


def test_unchanged_means_previous_pose_cyclically():
    filled = parse_motion(TEXT, "t").filled()
    # '*' holds the previous pose's value; a leading '*' the value the loop's last defined pose left
    np.testing.assert_allclose(filled, [[-0.4, 0.7, -0.6], [-0.4, 1.0, -0.6], [-0.2, 1.0, -0.6]])


def test_sample_is_linear_and_loops():
    motion = parse_motion(TEXT, "t")
    t = np.array([0.25, 0.75, 1.25, 2.0])
    got = motion.sample(t)
    np.testing.assert_allclose(got[0], [-0.4, 0.85, -0.6])
    np.testing.assert_allclose(got[1], [-0.3, 1.0, -0.6])
    np.testing.assert_allclose(got[2], got[0])  # one loop later
    np.testing.assert_allclose(got[3], motion.filled()[0])


def test_first_pose_after_zero_comes_from_the_last():
    motion = Motion(("LKneePitch",), np.array([0.2, 1.0]), np.array([[1.0], [0.6]]), ("a", "b"))
    np.testing.assert_allclose(motion.sample(np.array([0.0, 0.1, 0.2]))[:, 0], [0.6, 0.8, 1.0])


@pytest.mark.parametrize("text, line, words", [
    ("#WEBOTS_MOTION,V2.0,A\n00:00:000,P,1\n", 1, "header"),
    ("#WEBOTS_MOTION,V1.0,A,A\n00:00:000,P,1,1\n", 1, "twice"),
    ("#WEBOTS_MOTION,V1.0,A,B\n00:00:000,P,1,2\n00:00:100,P,1\n", 3, "1 angles for 2 joints"),
    ("#WEBOTS_MOTION,V1.0,A\n00:00:000,P,1\n0:1:5,P,1\n", 3, "mm:ss:mmm"),
    ("#WEBOTS_MOTION,V1.0,A\n00:00:500,P,1\n00:00:500,P,1\n", 3, "not after"),
    ("#WEBOTS_MOTION,V1.0,A\n\n00:00:000,P,one\n", 3, "not a number"),
    ("#WEBOTS_MOTION,V1.0,A\n00:00:000,P,inf\n", 2, "not finite"),
])
def test_bad_files_name_the_line(text, line, words):
    with pytest.raises(UsageError, match=f"line {line}: .*{words}"):
        parse_motion(text, "bad.motion")


def test_header_only_and_empty_files_are_errors():
    with pytest.raises(UsageError, match="no poses"):
        parse_motion("#WEBOTS_MOTION,V1.0,A\n", "x")
    with pytest.raises(UsageError, match="empty"):
        parse_motion("\n", "x")


def test_controller_holds_stand_pose_outside_the_file(robot):
    config = EpisodeConfig(episode_s=1.0)
    commands = motion_commands(robot, parse_motion(TEXT, "t"), config, "t")
    assert commands.shape == (config.ticks(robot), robot.model.nu)
    others = np.setdiff1d(np.arange(robot.model.nu), robot.joint_ids(["LHipPitch", "LKneePitch", "RHipPitch"]))
    np.testing.assert_allclose(commands[:, others], np.broadcast_to(robot.stand_ctrl[others], (len(commands), len(others))))
    knee = robot.joint_ids(["LKneePitch"])[0]
    assert commands[-1, knee] == pytest.approx(parse_motion(TEXT, "t").sample(np.array([1.49]))[0, 1], abs=1e-9)


def test_unknown_joint_is_named(robot):
    motion = parse_motion("#WEBOTS_MOTION,V1.0,LWristYaw\n00:00:000,P,0\n", "w")
    with pytest.raises(UsageError, match="LWristYaw"):
        motion_commands(robot, motion, EpisodeConfig(episode_s=1.0), "w.motion")


def test_export_gives_the_gaits_commands_from_the_stand_pose(robot, walk_result, tmp_path):
    result = load_result(walk_result)
    motion = gait_motion(robot, result, seconds=3.0, step_s=0.02)
    write_motion(tmp_path / "walk.motion", motion)
    motion = read_motion(tmp_path / "walk.motion")
    assert len(motion.joints) == 22 and motion.duration == pytest.approx(result.settle_s + 3.0)
    assert 0.015 < np.diff(motion.times).mean() < 0.025
    columns = robot.joint_ids([j if j != "RHipYawPitch" else "LHipYawPitch" for j in motion.joints])
    np.testing.assert_allclose(motion.poses[0], robot.stand_ctrl[columns], atol=1e-5)  # it ramps in itself
    # the keyframes are the gait's servo commands at their times (to the file's 1e-5 rad)
    commands = result.commands(robot, result.episode(3.0))
    ticks = np.arange(len(commands)) * robot.biped.physics.control_period
    expected = np.stack([np.interp(motion.times, ticks, commands[:, c]) for c in columns], axis=1)
    np.testing.assert_allclose(motion.poses, expected, atol=1e-5)


def test_an_exact_export_plays_as_the_gaits_own_commands(robot, walk_result):
    result = load_result(walk_result)
    motion = parse_motion(format_motion(gait_motion(robot, result, 3.0, 0.01), exact=True), "walk")
    played = motion_commands(robot, motion, EpisodeConfig(episode_s=3.0), "walk")  # no second settle blend
    np.testing.assert_allclose(played, result.commands(robot, result.episode(3.0)), atol=1e-12, rtol=0)


def test_export_keeps_the_sprint_schedule(robot):
    result = load_result(locate("frontal-sprint"))
    motion = gait_motion(robot, result, seconds=6.0, step_s=0.01)
    ids = robot.joint_ids([j if j != "RHipYawPitch" else "LHipYawPitch" for j in motion.joints])
    sprint = result.commands(robot, result.episode(6.0))
    steady = result.commands(robot, dataclasses.replace(result.episode(6.0), tau_factors=(1.0,)))
    np.testing.assert_allclose(motion.poses[:-1], sprint[:, ids], atol=1e-12)
    assert np.abs(motion.poses[:-1] - steady[:, ids]).max() > 0.1


def test_exported_shipped_frontal_starts_at_stand_and_walks_in_its_check(robot, tmp_path, capsys):
    out = tmp_path / "walk.motion"
    assert main(["export", "frontal", "--motion", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["checked"]["fell"] is False and summary["seconds"] == 30.0
    motion = read_motion(out)
    stand = robot.stand_ctrl[robot.joint_ids([j if j != "RHipYawPitch" else "LHipYawPitch" for j in motion.joints])]
    np.testing.assert_allclose(motion.poses[0], stand, atol=1e-9)
    lane = load_lane(robot, out, summary["seconds"])  # the file played as `gaitgen race` plays it
    assert not race(robot, [lane], summary["seconds"]).metrics[0].fell[0]


def test_export_that_falls_is_refused_and_not_written(tmp_path, capsys):
    out = tmp_path / "walk.motion"  # 40 ms keyframes, linear in between: the knife-edge walk falls
    knife = Path(__file__).parent / "data" / "knife-edge-frontal.json"
    assert main(["export", str(knife), "--motion", str(out), "--step-ms", "40", "--seconds", "10"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "fell at" in err and "not written" in err
    assert not list(tmp_path.iterdir())


def test_shipped_keyframe_walk_walks_forward_for_30_s(robot):
    motion = read_motion(resources.files("gaitgen.gaits") / "keyframe-walk.motion")
    config = EpisodeConfig(episode_s=30.0)
    with Engine(robot, 1) as engine:
        traj = engine.simulate(motion_commands(robot, motion, config, "keyframe-walk")[None], config, Task.of(robot))
    metrics = Task.of(robot).score(traj)
    assert not metrics.fell[0]
    assert 0.03 <= metrics.speed_mps[0] <= 0.08
    assert metrics.drift_m[0] < 0.2 and abs(metrics.heading_change_rad[0]) < 0.3


def test_export_command(walk_result, tmp_path, capsys):
    out = tmp_path / "gait.motion"
    assert main(["export", str(walk_result), "--motion", str(out), "--seconds", "2", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["joints"] == 22 and summary["seconds"] == 2 and out.is_file()
    assert read_motion(out).duration == pytest.approx(summary["duration_s"])


@pytest.mark.parametrize("args, words", [
    (["export", "missing.json", "--motion", "{tmp}/a.motion"], "not found"),
    (["export", "{result}", "--motion", "{tmp}/a.txt"], "must end in .motion"),
    (["export", "{result}", "--motion", "{tmp}/no/such/dir/a.motion"], "does not exist"),
    (["export", "{result}", "--motion", "{tmp}/a.motion", "--seconds", "0"], "--seconds"),
])
def test_export_bad_input_exits_2_with_one_line(args, words, walk_result, tmp_path, capsys):
    argv = [a.format(tmp=tmp_path, result=walk_result) for a in args]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err
    assert not list(tmp_path.glob("*.motion"))
