"""Any biped: a robot is an MJCF file plus a role map. The Booster T1 and K1 come from the installed
rcsssmj package; a user's robot is a role map beside its own MJCF file (here: copies of the K1's,
edited to make each mistake a user can make)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import mujoco
import numpy as np
import pytest

from gaitgen.cli import main
from gaitgen.errors import UsageError
from gaitgen.gaits import load_gait
from gaitgen.robots import biped, load, robot_names

ROBOTS_DIR = Path(__file__).resolve().parents[1] / "src" / "gaitgen" / "robots"


def _refused(capsys, *argv: str) -> str:
    assert main(list(argv)) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    return err


@pytest.fixture()
def user_robot(tmp_path: Path) -> Path:
    """The K1 as a user brings a robot: its MJCF file (meshes beside it) and a role map, in a folder of theirs."""
    source = Path(biped("k1").mjcf).parent
    folder = tmp_path / "myrobot"
    shutil.copytree(source, folder)
    rolemap = (ROBOTS_DIR / "k1" / "robot.toml").read_text()
    rolemap = rolemap.replace('name = "k1"', 'name = "mybot"')
    rolemap = rolemap.replace('mjcf = { package = "rcsssmj", path = "resources/robots/K1/robot.xml" }', 'mjcf = { file = "robot.xml" }')
    (folder / "robot.toml").write_text(rolemap)
    return folder


def test_the_shipped_robots_are_the_nao_and_the_league_robots() -> None:
    assert robot_names() == ("nao-h25", "k1", "t1")


@pytest.mark.parametrize("name, dof, mass", [("t1", 23, 31.6), ("k1", 22, 19.7)])
def test_a_league_robot_is_its_file_with_gaitgens_servo_and_sensors(name: str, dof: int, mass: float) -> None:
    robot = load(name)
    original = mujoco.MjModel.from_xml_path(robot.biped.mjcf)
    assert robot.model.nu == dof and original.nu == 3 * dof  # the server's three actuators a joint, replaced by one
    assert abs(mujoco.mj_getTotalmass(robot.model) - mass) < 0.1
    assert mujoco.mj_getTotalmass(robot.model) == pytest.approx(mujoco.mj_getTotalmass(original))
    for joint in range(1, original.njnt):  # ranges and armature of the file kept
        mine = robot.model.joint(original.joint(joint).name)
        assert np.array_equal(mine.range, original.jnt_range[joint]) and mine.armature == original.dof_armature[joint + 5]
    knee = robot.model.actuator("Left_Knee_Pitch")  # the league's motor: kp (q* - q) - kd q', clipped as one
    assert knee.biasprm[2] == -robot.biped.servo.damping and knee.forcerange[1] == robot.biped.joint("Left_Knee_Pitch").max_torque
    assert robot.model.joint("Left_Knee_Pitch").damping == original.joint("Left_Knee_Pitch").damping
    for sensor in ("accelerometer", "gyro", "LFsrFL", "RFsrRR", f"q_{robot.joint_names[0]}"):
        robot.model.sensor(sensor)
    assert robot.biped.resolve("left_knee") == "Left_Knee_Pitch"


@pytest.mark.parametrize("name", ["t1", "k1"])
def test_a_league_robot_stands_on_its_settled_keyframe(name: str, capsys) -> None:
    assert main(["stand", "--robot", name, "--seconds", "4", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert not report["fell"] and report["drift_m"] < 0.01 and report["max_tilt_deg"] < 2
    assert report["foot_force_over_weight"] == pytest.approx(1.0, abs=0.05)  # the FSR cells carry the robot


def test_a_gait_by_role_fits_each_robot() -> None:
    nao, t1 = load_gait("frontal", load("nao-h25")), load_gait("frontal", load("t1"))
    assert nao.joints == t1.joints == ("left_hip_pitch", "left_knee", "left_ankle_pitch",
                                       "right_hip_pitch", "right_knee", "right_ankle_pitch")
    assert t1.tau_range == pytest.approx(tuple(1.6 * v for v in nao.tau_range))
    low, high = t1.offset_ranges["left_ankle_pitch"]  # cut so that the ankle stays inside the T1's -0.87 rad
    assert low > nao.offset_ranges["left_ankle_pitch"][0] and low - 0.5 * 1.5 >= -0.87 - 1e-9


def test_a_users_robot_is_a_role_map_beside_its_mjcf(user_robot: Path, capsys) -> None:
    assert main(["model", "--robot", str(user_robot / "robot.toml"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["robot"] == "mybot"
    assert main(["stand", "--robot", str(user_robot / "robot.xml"), "--seconds", "2", "--json"]) == 0  # the map beside it
    assert not json.loads(capsys.readouterr().out)["fell"]


def test_a_joint_that_bends_the_other_way_is_mapped_with_sign_minus_one(user_robot: Path, tmp_path: Path) -> None:
    """The K1's left knee with its axis reversed in the file, mapped with sign -1: gaitgen reverses it
    back, so the robot is the same one, number for number (a gait's episode gives the same states)."""
    from gaitgen.control.timeline import EpisodeConfig
    from gaitgen.sim.evaluate import Evaluator

    flipped = tmp_path / "flipped"
    shutil.copytree(user_robot, flipped)
    xml = (flipped / "robot.xml").read_text()
    knee = 'name="Left_Knee_Pitch" axis="0 1 0" range="0 2.23"'
    assert knee in xml
    (flipped / "robot.xml").write_text(xml.replace(knee, 'name="Left_Knee_Pitch" axis="0 -1 0" range="-2.23 0"'))
    toml = (flipped / "robot.toml").read_text()
    (flipped / "robot.toml").write_text(toml.replace('left_knee = "Left_Knee_Pitch"',
                                                     'left_knee = { joint = "Left_Knee_Pitch", sign = -1 }'))
    runs = []
    for folder in (user_robot, flipped):
        robot = load(str(folder / "robot.toml"))
        knee_id = robot.model.joint("Left_Knee_Pitch").id
        gait = load_gait("frontal", robot)
        evaluator = Evaluator(robot, gait, "limit-cycle", EpisodeConfig(episode_s=1.0), workers=1)
        traj = evaluator.trajectories(np.full((1, evaluator.genome.size), 0.5), keep_qpos=True)
        runs.append((robot.model.jnt_axis[knee_id].copy(), robot.model.jnt_range[knee_id].copy(), traj.qpos.copy()))
        evaluator.close()
    (axis, limits, qpos), (axis2, limits2, qpos2) = runs
    assert np.array_equal(axis, axis2) and np.array_equal(limits, limits2)
    assert np.isfinite(qpos).sum() > 1000 and np.allclose(qpos, qpos2, atol=1e-12, equal_nan=True)
    bad = toml.replace('left_knee = "Left_Knee_Pitch"', 'left_knee = { joint = "Left_Knee_Pitch", sign = 2 }')
    (flipped / "bad.toml").write_text(bad)
    with pytest.raises(UsageError, match="roles.left_knee"):
        biped(str(flipped / "bad.toml"))


@pytest.mark.parametrize("edit, needle", [
    (lambda xml, toml: (xml.replace("<worldbody>", "<worldbody><geom type='nonsense'/>"), toml), "does not compile"),
    (lambda xml, toml: (xml, toml.replace('left_knee = "Left_Knee_Pitch"', 'left_knee = "Left_Knee"')),
     "roles.left_knee: Left_Knee is not a hinge joint"),
    (lambda xml, toml: (xml, toml.replace('left = { body = "left_foot_link" }', 'left = { body = "left_foot_link", sole = "x" }')),
     "feet.left.sole: x is not a geom"),
    (lambda xml, toml: (xml, toml.replace('left = { body = "left_foot_link" }', 'left = { body = "left_foot" }')),
     "feet.left.body: left_foot is not a body"),
    (lambda xml, toml: (xml, toml.replace("left_knee = 0.4", "left_knee = 3.0")),
     "stand.left_knee = 3 is outside Left_Knee_Pitch's range"),
    (lambda xml, toml: (xml, toml.replace('left_hip_yaw = "Left_Hip_Yaw"\n', "")), "roles.left_hip_yaw: missing"),
    (lambda xml, toml: (xml, toml.replace("kp = 120.0", "kp = -1")), "servo.kp: must be > 0"),
])
def test_a_bad_robot_is_one_line_and_nothing_is_written(user_robot: Path, tmp_path: Path, capsys, edit, needle) -> None:
    xml, toml = edit((user_robot / "robot.xml").read_text(), (user_robot / "robot.toml").read_text())
    (user_robot / "robot.xml").write_text(xml)
    (user_robot / "robot.toml").write_text(toml)
    out = tmp_path / "run"
    err = _refused(capsys, "evolve", "frontal", "--robot", str(user_robot / "robot.toml"), "--generations", "1",
                   "--out", str(out))
    assert needle in err
    assert not out.exists()


def test_an_unknown_robot_names_the_known_ones(capsys) -> None:
    err = _refused(capsys, "model", "--robot", "t2")
    assert "t1" in err and "k1" in err and "nao-h25" in err


def test_a_result_of_another_robot_is_refused(capsys) -> None:
    err = _refused(capsys, "replay", "frontal", "--robot", "t1", "--seconds", "1")
    assert "nao-h25" in err and "t1" in err


def test_naoqi_commands_are_the_naos(capsys) -> None:
    err = _refused(capsys, "naoqi-sim", "--robot", "t1", "--seconds", "1")
    assert "Nao only" in err


def test_drive_by_gait_names_walks_the_robot_s_own_shipped_result(capsys) -> None:
    assert main(["drive", "0:forward 5:stop", "--robot", "t1", "--seconds", "9", "--json"]) == 0
    run = json.loads(capsys.readouterr().out)
    assert not run["fell"]  # it stops and stands: its champion was checked for that (`must_stop`)
    forward = run["segments"][0]
    assert forward["command"] == "forward" and forward["vx"] > 0.2  # t1-frontal: the Nao's frontal is refused on the T1
    err = _refused(capsys, "drive", "0:forward 3:left", "--robot", "t1")
    assert "t1-lateral-left.json" in err and "known: forward, stop" in err
