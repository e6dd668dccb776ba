"""`gaitgen transfer`: the robot table as a URDF in a real PyBullet, and a result run in both engines."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from gaitgen.robots.servo import servo_force_limit

pb = pytest.importorskip("pybullet")  # the [pybullet] extra

from gaitgen.cli import main  # noqa: E402
from gaitgen.engines.pybullet.robot import PyBulletRobot
from gaitgen.sensing.posture import fallen

WALK = Path(__file__).parent / "data" / "frontal-walk.json"


@pytest.fixture(scope="module")
def world(robot):
    world = PyBulletRobot(robot)
    yield world
    world.close()


def test_urdf_has_the_tables_masses_inertias_and_joint_limits(robot, world) -> None:
    cid, body, model = world.client, world.body, robot.model
    links = {-1: robot.biped.root} | {i: pb.getJointInfo(body, i, physicsClientId=cid)[12].decode()
                                      for i in range(pb.getNumJoints(body, physicsClientId=cid))}
    total = sum(pb.getDynamicsInfo(body, i, physicsClientId=cid)[0] for i in links)
    assert total == pytest.approx(mujoco.mj_getTotalmass(model), abs=1e-6)
    assert total == pytest.approx(5.305, abs=1e-3)
    for index, name in links.items():  # both engines diagonalise the full inertia about the CoM
        info = pb.getDynamicsInfo(body, index, physicsClientId=cid)
        assert sorted(info[2]) == pytest.approx(sorted(model.body(name).inertia), rel=1e-6), name
        assert info[3] == pytest.approx(model.body(name).ipos, abs=1e-9), name
    kinds = {}
    for i in range(pb.getNumJoints(body, physicsClientId=cid)):
        info = pb.getJointInfo(body, i, physicsClientId=cid)
        name = info[1].decode()
        kinds[name] = info[2]
        if info[2] == pb.JOINT_REVOLUTE:
            joint = robot.biped.joint(name)
            assert info[8:10] == pytest.approx(tuple(model.joint(name).range)), name
            limit = servo_force_limit(joint, robot.biped.servo)  # MuJoCo's actuator force range, the same number
            assert (info[10], info[11]) == pytest.approx((limit, joint.max_speed)), name
            if name in robot.joint_names:
                assert limit == pytest.approx(model.actuator(name).forcerange[1]), name
    assert sorted(n for n, k in kinds.items() if k == pb.JOINT_REVOLUTE) == sorted(j.name for j in robot.biped.hinges)
    assert sorted(n for n, k in kinds.items() if k == pb.JOINT_FIXED) == ["LWrist", "RWrist"]


def test_standing_robot_holds_its_stand_pose_in_pybullet(robot, world) -> None:
    world.reset(robot.stand_qpos)
    torso = world.hold(3.0, robot.stand_ctrl)
    assert not fallen(torso[:, 2], torso[:, 3:7], robot.stand_height).any()
    assert np.abs(torso[:, 2] - robot.stand_qpos[2]).max() < 0.02  # MuJoCo's settled torso height
    assert np.linalg.norm(torso[-1, :2] - robot.stand_qpos[:2]) < 0.01
    forces = sum(c[9] for c in pb.getContactPoints(world.body, world.floor, physicsClientId=world.client))
    assert forces == pytest.approx(robot.weight, rel=0.02)  # the feet carry the weight, nothing else does


def test_transfer_json_has_both_engines_mujoco_as_replay_and_a_real_pybullet_run() -> None:
    from gaitgen.playback.replay import replay
    from gaitgen.results import read_result

    walk = "frontal"  # the shipped result, which walks in PyBullet too (the test walk falls there at once)
    run = subprocess.run([sys.executable, "-m", "gaitgen.cli", "transfer", walk, "--engine", "pybullet",
                          "--seconds", "5", "--json"], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stderr == ""  # PyBullet's build banner is kept off stderr too
    out = json.loads(run.stdout)  # one object, nothing else on stdout
    keys = {"speed_mps", "distance_m", "drift_m", "fell", "fall_time_s"}
    assert keys <= set(out["mujoco"]) and keys <= set(out["pybullet"])
    metrics, _ = replay(read_result(walk), 5.0)
    expected = metrics.row(0)
    for key in keys:
        assert out["mujoco"][key] == expected[key], key
    bullet = out["pybullet"]
    assert bullet["failure"] is None
    assert abs(bullet["distance_m"]) > 0.05 and bullet["drift_m"] > 0  # the torso moved under PyBullet's physics
    assert bullet["distance_m"] != out["mujoco"]["distance_m"]
    assert out["speed_ratio"] == pytest.approx(bullet["speed_mps"] / out["mujoco"]["speed_mps"])


@pytest.mark.parametrize("argv, words", [
    (["transfer", str(WALK), "--engine", "ode"], "invalid choice: 'ode'"),
    (["transfer", "no-such-result.json", "--engine", "pybullet"], "no-such-result.json not found"),
    (["transfer", str(WALK)], "--engine"),
])
def test_transfer_bad_input_is_one_line_and_exit_2(argv, words, capsys) -> None:
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert words in captured.err and captured.err.count("\n") == 1


def test_standing_robot_reads_the_same_sensors_in_both_engines(robot) -> None:
    """PyBullet's sensors under ALMemory's names, against MuJoCo's (`sensing.keys`) on the standing robot."""
    from gaitgen.engines.pybullet.robot import standing
    from gaitgen.engines.pybullet.sensors import BulletSensors
    from gaitgen.robots.model import STAND_KEY
    from gaitgen.sensing.sensors import Sensors

    model = robot.model
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(STAND_KEY).id)
    data.ctrl[:] = robot.stand_ctrl
    for _ in range(200):
        mujoco.mj_step(model, data)
    mujoco.mj_forward(model, data)
    world = standing(robot)
    try:
        sensors = BulletSensors(world)
        keys = sensors.keys
        mine, bullet = Sensors(robot), sensors.read()
        mj = mine.select(mine.read(data), keys)
        kind = lambda word: np.array([word in key for key in keys])  # noqa: E731
        joints, cells, totals = kind("/Position/"), kind("/FSR/") & ~kind("TotalWeight"), kind("TotalWeight")
        assert np.abs(bullet[joints] - mj[joints]).max() < 0.005  # rad
        assert np.abs(bullet[kind("/Angle")] - mj[kind("/Angle")]).max() < 0.005  # rad; AngleY ~ 0.17: leaning forward
        assert mj[kind("AngleY")][0] > 0.1 and np.abs(bullet[kind("/Gyroscope")]).max() < 0.01  # at rest
        assert bullet[totals] == pytest.approx(mj[totals], abs=0.05)  # kg on each foot
        assert bullet[totals].sum() == pytest.approx(mujoco.mj_getTotalmass(model), rel=0.02)
        # each cell carries its share (a flat sole on four corners is statically indeterminate: the
        # engines split a foot's load along its diagonals differently, its centre of pressure alike)
        assert np.abs(bullet[cells] - mj[cells]).max() < 0.25
        cell = np.array([key.split("/")[-3] for key in keys])  # FrontLeft ... RearRight
        for foot in ("LFoot", "RFoot"):
            for a, b in (("Front", "Rear"), ("Left", "Right")):
                on = [kind(foot) & cells & (np.char.find(cell, side) >= 0) for side in (a, b)]
                assert bullet[on[0]].sum() - bullet[on[1]].sum() == pytest.approx(mj[on[0]].sum() - mj[on[1]].sum(),
                                                                                  abs=0.1)
        # the gyroscope in the torso frame: the same body-frame spin read back by each engine
        spin = np.array([0.3, -0.2, 0.1])
        data.qvel[3:6] = spin
        mujoco.mj_forward(model, data)
        w, x, y, z = world.torso()[3:7]
        turn = np.array(pb.getMatrixFromQuaternion([x, y, z, w])).reshape(3, 3)
        pb.resetBaseVelocity(world.body, [0, 0, 0], (turn @ spin).tolist(), physicsClientId=world.client)
        gyro = kind("/Gyroscope")
        assert mine.select(mine.read(data), keys)[gyro] == pytest.approx(spin, abs=1e-9)
        assert sensors.read()[gyro] == pytest.approx(spin, abs=1e-9)
    finally:
        world.close()


def test_transfer_runs_a_closed_loop_gait_on_pybullets_sensors(robot) -> None:
    from gaitgen.engines.pybullet.robot import standing
    from gaitgen.engines.pybullet.sensors import BulletSensors
    from gaitgen.playback.replay import replay
    from gaitgen.results import read_result
    from gaitgen.sensing.state import columns

    result = read_result("frontal-feedback")
    run = subprocess.run([sys.executable, "-m", "gaitgen.cli", "transfer", "frontal-feedback", "--engine", "pybullet",
                          "--seconds", "2", "--json"], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    out = json.loads(run.stdout)
    metrics, _ = replay(result, 2.0)  # the closed-loop replay
    assert out["mujoco"] == {key: metrics.row(0)[key] for key in out["mujoco"]}
    assert out["pybullet"]["failure"] is None and abs(out["pybullet"]["distance_m"]) > 0.01
    assert set(out) >= {"mujoco", "pybullet", "speed_ratio"}
    # the feedback reads PyBullet: its reflexes move the ankle rolls (no oscillator of their own)
    world = standing(robot)
    try:
        controller = result.controller(robot, result.episode(1.0))
        sensors = BulletSensors(world)
        wanted = columns(sensors.keys, controller.keys)
        roll = robot.joint_ids(["LAnkleRoll"])[0]
        moved = 0.0
        for k in range(100):
            command = controller(k, sensors.read()[None, wanted])[0]
            moved = max(moved, abs(float(command[roll] - robot.stand_ctrl[roll])))
            for _ in range(robot.control_substeps):
                world.step(command)
        assert moved > 1e-4
    finally:
        world.close()


def test_a_walk_engine_transfers_on_its_default_command_in_both_engines(capsys) -> None:
    """Both rows walk the engine's default (0.2, 0, 0): MuJoCo's is `replay --command` of it (it was
    the validation schedule's, against PyBullet's one command: a ratio of two different walks)."""
    from gaitgen.playback.replay import replay
    from gaitgen.results import read_result

    result = read_result("walk")
    assert main(["transfer", "walk", "--engine", "pybullet", "--seconds", "3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    metrics, _ = replay(result, 3.0, command=result.walk_command)
    assert out["mujoco"] == {key: metrics.row(0)[key] for key in out["mujoco"]}
    assert out["mujoco"]["speed_mps"] > 0.1 and out["pybullet"]["speed_mps"] > 0.1  # both walk forward
    assert abs(out["mujoco"]["heading_change_rad"]) < 0.3
    assert main(["transfer", "walk", "--engine", "pybullet", "--seconds", "1"]) == 0
    header = capsys.readouterr().out.splitlines()[0]
    assert "default command (vx, vy, yaw) = (" + ", ".join(f"{v:g}" for v in result.walk_command) + ")" in header


def test_a_turning_gait_transfers_on_its_yaw_rate(capsys) -> None:
    assert main(["transfer", "turn-left", "--engine", "pybullet", "--seconds", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["ratio_of"] == "yaw_rate_rps" and out["mujoco"]["yaw_rate_rps"] > 0.3
    assert out["speed_ratio"] == pytest.approx(out["pybullet"]["yaw_rate_rps"] / out["mujoco"]["yaw_rate_rps"])
