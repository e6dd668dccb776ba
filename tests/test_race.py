"""Races: lanes in one scene that do not interact, scored like single-robot replays."""

import json
import shutil
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from gaitgen.cli import main
from gaitgen.control.timeline import EpisodeConfig
from gaitgen.playback.motion import motion_commands, read_motion
from gaitgen.playback.race import load_lane, race
from gaitgen.playback.replay import replay
from gaitgen.results import read_result as load_result
from gaitgen.robots.scene import lane_bits as _lane_bits
from gaitgen.robots.scene import lanes_scene
from gaitgen.sim.engine import Engine
from gaitgen.sim.task import Task

WALK = Path(__file__).parent / "data" / "frontal-walk.json"  # the test walk (gaitgen evolve frontal --seed 0)
KEYFRAME_WALK = resources.files("gaitgen.gaits") / "keyframe-walk.motion"
# from the stand pose, bends forward at the hips with straight knees: falls on its face after the settle
TOPPLE = ("#WEBOTS_MOTION,V1.0,LHipPitch,RHipPitch,LKneePitch,RKneePitch\n"
          "00:00:000,Stand,-0.45,-0.45,0.7,0.7\n00:01:000,Stand,-0.45,-0.45,0.7,0.7\n00:02:000,Bow,-1.3,-1.3,0.0,0.0\n"
          "00:09:000,Bow,-1.3,-1.3,0.0,0.0\n")
# MuJoCo solves each constraint island (here: each robot) on its own, so a lane differs from the
# robot alone only by rounding (its robot sits 0.5 or 1.5 m off the origin), which the walk's
# contacts amplify. Measured over 8 s: 1e-15 m in three lanes, 3e-6 m in the fourth. With one
# solve for the whole scene (mjDSBL_ISLAND) the same lanes differ by 0.6 to 9 mm. 1e-4 m
# separates the two with a factor of 30 either side.
TOLERANCE_M = 1e-4


@pytest.fixture()
def walk_result(tmp_path):
    path = tmp_path / "walk.json"
    shutil.copy(WALK, path)
    return path


@pytest.fixture()
def topple(tmp_path):
    path = tmp_path / "topple.motion"
    path.write_text(TOPPLE)
    return path


def _alone(robot, path, seconds):
    """A motion's single-robot run: the evaluation engine on the plain robot model."""
    config = EpisodeConfig(episode_s=seconds)
    with Engine(robot, 1) as engine:
        traj = engine.simulate(motion_commands(robot, read_motion(path), config, str(path))[None], config, Task.of(robot))
    return Task.of(robot).score(traj), traj


def test_a_robot_alone_equals_its_lane(robot, walk_result, topple):
    seconds = 8.0
    paths = [walk_result, KEYFRAME_WALK, topple, walk_result]
    result = race(robot, [load_lane(robot, p, seconds) for p in paths], seconds)
    walk_metrics, walk_traj = replay(load_result(walk_result), seconds)
    singles = [(walk_metrics, walk_traj), _alone(robot, KEYFRAME_WALK, seconds), _alone(robot, topple, seconds),
               (walk_metrics, walk_traj)]
    for lane, metrics, traj, (alone, alone_traj) in zip(result.lanes, result.metrics, result.trajectories, singles):
        assert metrics.fell[0] == alone.fell[0], lane.name
        assert abs(metrics.distance_m[0] - alone.distance_m[0]) < TOLERANCE_M, lane.name
        assert abs(metrics.drift_m[0] - alone.drift_m[0]) < TOLERANCE_M, lane.name
        steps = min(traj.torso.shape[1], alone_traj.torso.shape[1])
        np.testing.assert_allclose(traj.torso[0, :steps], alone_traj.torso[0, :steps], atol=TOLERANCE_M)
    rows = result.rows()
    assert [r["fell"] for r in rows] == [False, False, True, False]
    assert rows[2]["fall_time_s"] == pytest.approx(singles[2][0].fall_time_s[0], abs=1e-9)
    assert rows[0]["speed_mps"] > 0.15 and 0.03 < rows[1]["speed_mps"] < 0.08


def test_lanes_cannot_collide(robot):
    scene = lanes_scene(robot.biped, robot.model, robot.joint_names, 4)
    model = scene.model
    assert model.nu == 4 * robot.model.nu and model.nq == 4 * robot.model.nq
    # lane 0 keeps the robot's own contact bits: its robot is the single robot
    single = robot.model
    assert all(_lane_bits(int(m), 0) == int(m) for m in np.r_[single.geom_contype, single.geom_conaffinity])
    lane = np.full(model.ngeom, -1)
    for k in range(4):
        lane[[model.geom(g).name.startswith(f"lane{k}/") for g in range(model.ngeom)]] = k
    ct, ca = model.geom_contype.astype(int), model.geom_conaffinity.astype(int)
    touch = ((ct[:, None] & ca[None, :]) | (ct[None, :] & ca[:, None])) != 0
    robots = lane >= 0
    across = robots[:, None] & robots[None, :] & (lane[:, None] != lane[None, :])
    within = robots[:, None] & robots[None, :] & (lane[:, None] == lane[None, :])
    assert not (touch & across).any()
    assert (touch & within).any()  # the legs still collide with each other inside a lane
    floor = model.geom("floor").id
    assert touch[floor, robots].sum() == robots.sum()  # and every robot geom with the floor
    assert np.ptp(scene.offsets) == pytest.approx(3.0)


def test_race_json(walk_result, tmp_path, capsys):
    plot, video = tmp_path / "race.png", tmp_path / "race.mp4"
    argv = ["race", str(walk_result), str(KEYFRAME_WALK), "--seconds", "1", "--json", "--plot", str(plot),
            "--video", str(video)]
    assert main(argv) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["seconds"] == 1.0
    assert [lane["name"] for lane in summary["lanes"]] == ["walk", "keyframe-walk"]
    for lane in summary["lanes"]:
        assert {"name", "speed_mps", "fell", "fall_time_s", "distance_m"} <= set(lane)
        assert isinstance(lane["speed_mps"], float) and lane["fell"] is False and lane["fall_time_s"] is None
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert summary["video_frames"] >= 25 and video.stat().st_size > 0


def test_a_shipped_motion_by_name(walk_result, capsys):
    assert main(["race", str(walk_result), "keyframe-walk", "--seconds", "0.5", "--json"]) == 0
    lanes = json.loads(capsys.readouterr().out)["lanes"]
    assert [lane["name"] for lane in lanes] == ["walk", "keyframe-walk"]


def test_race_human_table_names_duplicates(walk_result, capsys):
    assert main(["race", str(walk_result), str(walk_result), "--seconds", "0.5"]) == 0
    out = capsys.readouterr().out
    assert "walk (2)" in out and "speed (m/s)" in out


@pytest.mark.parametrize("lanes, extra, words", [
    (["{tmp}/nothing.json"], [], "not found"),
    (["{tmp}/lane.txt"], [], "give a result file (.json) or a keyframe motion (.motion)"),
    (["{tmp}/wrist.motion"], [], "LWristYaw"),
    (["{keyframe}"], ["--plot", "{tmp}/race.jpg"], "--plot must end in .png"),
    (["{keyframe}"], ["--video", "{tmp}/race.avi"], "--video must end in .mp4"),
    (["keyframe-run"], [], "not a file, nor a shipped motion or result (shipped: keyframe-walk"),
    (["{keyframe}"], ["--video", "{tmp}/no/dir/race.mp4"], "does not exist"),
    (["{keyframe}"], ["--seconds", "0"], "--seconds"),
    (["{keyframe}"] * 15, [], "1 to 14 lanes"),
])
def test_race_bad_input_exits_2_with_one_line(lanes, extra, words, tmp_path, capsys):
    (tmp_path / "lane.txt").write_text("")
    (tmp_path / "wrist.motion").write_text("#WEBOTS_MOTION,V1.0,LWristYaw\n00:00:000,P,0\n")
    argv = ["race", *(a.format(tmp=tmp_path, keyframe=KEYFRAME_WALK) for a in lanes + extra)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err
    assert not list(tmp_path.glob("race*"))


def test_a_lateral_lane_scores_as_its_replay(robot, tmp_path):
    """Lanes score with their gait's own Task (heading weight included), as `replay` does."""
    from gaitgen.control.timeline import EpisodeConfig
    from gaitgen.gaits import Genome, load_gait
    from gaitgen.results import result_data, write_result

    gait = load_gait("lateral-left", robot)
    genome = Genome.of(gait, "limit-cycle")
    genes = np.random.default_rng(4).random(genome.size)
    metrics = {"fitness": 0.0}
    path = tmp_path / "lateral.json"
    write_result(path, result_data(robot=robot, gait=gait, genome=genome, genes=genes, run={}, generation=0, metrics=metrics,
                                   validation=metrics, episode=EpisodeConfig(), validation_s=30.0))
    seconds = 4.0
    alone, _ = replay(load_result(path), seconds)
    raced = race(robot, [load_lane(robot, path, seconds), load_lane(robot, KEYFRAME_WALK, seconds)], seconds)
    assert gait.heading_weight > 0 and abs(alone.heading_change_rad[0]) > 1e-3  # the weight matters here
    assert raced.metrics[0].fitness[0] == pytest.approx(alone.fitness[0], abs=TOLERANCE_M)


def test_a_closed_loop_result_races_against_an_open_loop_one(robot, walk_result):
    """A lane's controller may read its robot's sensors: frontal-feedback (reflexes and a contact pull)
    beside the open-loop test walk, each as its own replay."""
    seconds = 5.0
    lanes = [load_lane(robot, Path("frontal-feedback"), seconds), load_lane(robot, walk_result, seconds)]
    assert lanes[0].controller.keys and not lanes[1].controller.keys
    result = race(robot, lanes, seconds)
    for name, metrics in zip(("frontal-feedback", str(walk_result)), result.metrics):
        alone, _ = replay(load_result(name), seconds)
        assert metrics.fell[0] == alone.fell[0] == False  # noqa: E712
        assert abs(metrics.distance_m[0] - alone.distance_m[0]) < TOLERANCE_M, name
    assert result.metrics[0].distance_m[0] > 1.5  # it walked: about 0.45 m/s
