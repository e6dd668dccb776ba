"""The simulated Nao: the reference numbers, the servos, standing still, and the MJCF export."""

from __future__ import annotations

import json
import re
from pathlib import Path

import mujoco
import numpy as np
import pytest

from gaitgen.cli import main
from gaitgen.playback.stand import stand

REFERENCE = Path(__file__).resolve().parents[2] / "shared" / "reference" / "nao-h25.md"
ACTUATED = (
    "HeadYaw HeadPitch LShoulderPitch LShoulderRoll LElbowYaw LElbowRoll RShoulderPitch RShoulderRoll "
    "RElbowYaw RElbowRoll LHipYawPitch LHipRoll LHipPitch LKneePitch LAnklePitch LAnkleRoll RHipRoll "
    "RHipPitch RKneePitch RAnklePitch RAnkleRoll"
).split()


# The leg motors' facts from the reference (Maxon RE-max 24): stall torque, no-load speed,
# and the reduction of each leg joint (the hip yaw-pitch has the roll joints' limits).
STALL_NM, NO_LOAD_RAD_S = 0.0595, 8300 * 2 * np.pi / 60
LEG_REDUCTION = {f"{side}{name}": (130.85 if name in ("HipPitch", "KneePitch", "AnklePitch") else 201.3)
                 for side in "LR" for name in ("HipYawPitch", "HipRoll", "HipPitch", "KneePitch", "AnklePitch", "AnkleRoll")}


def reference_joints() -> dict[str, tuple[float, float, float, float]]:
    """(lower, upper, max torque, max speed) per joint, parsed from the reference's table."""
    if not REFERENCE.exists():
        pytest.skip("shared/reference/nao-h25.md not beside the repository")
    rows = {}
    for line in REFERENCE.read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 8 and re.fullmatch(r"[LR]?[A-Z]\w+", cells[0]) and "->" in cells[1]:
            rows[cells[0]] = tuple(float(c) for c in cells[4:8])
    return rows


def test_model_compiles_with_the_21_actuators(robot):
    names = [robot.model.actuator(i).name for i in range(robot.model.nu)]
    assert sorted(names) == sorted(ACTUATED)
    assert robot.model.njnt == 23  # 22 hinges + the free joint
    assert robot.model.nbody - 1 == 25


def test_mass_is_the_reference_total(robot):
    assert mujoco.mj_getTotalmass(robot.model) == pytest.approx(5.305, rel=0.005)


def test_joint_ranges_and_limits_equal_the_reference(robot):
    reference = reference_joints()
    assert len(reference) == 22
    for name, (lower, upper, torque, speed) in reference.items():
        joint = robot.model.joint(name)
        assert tuple(joint.range) == pytest.approx((lower, upper), abs=1e-9), name
        if name in ACTUATED:
            actuator = robot.model.actuator(name)
            assert robot.biped.joint(name).max_speed == speed
            if name not in LEG_REDUCTION:  # no motor data: the table max torque
                assert tuple(actuator.forcerange) == pytest.approx((-torque, torque)), name
                continue
            # legs: the torque that holds max speed against the damping, within the motor's stall
            limit = robot.biped.servo.damping * speed
            assert tuple(actuator.forcerange) == pytest.approx((-limit, limit)), name
            assert limit <= STALL_NM * LEG_REDUCTION[name], name


def test_hip_yaw_pitch_coupling_holds_while_driven(robot):
    model, data = robot.model, robot.new_data()
    left = model.joint("LHipYawPitch").qposadr[0]
    right = model.joint("RHipYawPitch").qposadr[0]
    actuator = model.actuator("LHipYawPitch").id
    gap, travel = [], []
    for step in range(600):
        data.ctrl[:] = robot.stand_ctrl
        data.ctrl[actuator] = -0.5 * np.sin(step * model.opt.timestep * 2 * np.pi)
        mujoco.mj_step(model, data)
        gap.append(abs(data.qpos[left] - data.qpos[right]))
        travel.append(data.qpos[left])
    assert np.ptp(travel) > 0.3  # it really moved
    assert max(gap) < 2e-3


def test_stands_30_s_without_falling_or_drifting(robot):
    report = stand(robot, 30.0)
    assert not report.fell
    assert report.drift_m < 0.01
    assert report.min_torso_height_m > 0.3


def test_foot_sensors_carry_the_weight_while_standing(robot):
    report = stand(robot, 3.0)
    assert report.foot_force_over_weight == pytest.approx(1.0, abs=0.05)


def _servo_step(robot, model, data, joint: str, target: float, seconds: float):
    """A step command on `joint` (slewed as every command is), stepped: yields each physics step's
    joint speed before it, the step done."""
    index = robot.joint_ids([joint])[0]
    dof = model.joint(joint).dofadr[0]
    commanded = robot.stand_ctrl.copy()
    step_target = commanded.copy()
    step_target[index] = target
    for _ in range(int(seconds / robot.biped.physics.control_period)):
        commanded = robot.limit_targets(step_target, commanded)
        data.ctrl[:] = commanded
        for _ in range(robot.control_substeps):
            speed = data.qvel[dof]
            mujoco.mj_step(model, data)
            yield speed


@pytest.mark.parametrize("joint,target", [("LKneePitch", 2.0), ("LShoulderPitch", -1.5), ("HeadYaw", 2.0)])
def test_servo_step_respects_speed_and_torque_limits(robot, joint, target):
    model, data = robot.model, robot.new_data()
    index = robot.joint_ids([joint])[0]
    dof = robot.qvel_index[index]
    speeds = []
    for _ in _servo_step(robot, model, data, joint, target, 2.0):
        speeds.append(abs(data.qvel[dof]))
        assert np.all(np.abs(data.actuator_force) <= robot.force_limit + 1e-9)
    assert max(speeds) <= robot.max_speed[index]
    start = robot.stand_qpos[robot.model.joint(joint).qposadr[0]]
    moved = (data.qpos[robot.qpos_index[index]] - start) / (target - start)
    assert moved > 0.4  # and it really went towards the target


@pytest.mark.parametrize("joint,target", [("LKneePitch", 2.0), ("LHipPitch", -1.5)])
def test_leg_pitch_servo_reaches_most_of_max_speed_on_the_motor_line(robot, joint, target):
    """A step on a leg pitch joint of the robot held in the air: its speed passes 5 rad/s
    (torque limit over damping, the old bound, was 2.8), never its max speed, and the torque
    the joint gets from motor and damping never leaves the motor's torque-speed line."""
    model, data = robot.held_in_air()
    index = robot.joint_ids([joint])[0]
    dof = model.joint(joint).dofadr[0]
    damping = model.dof_damping[dof]
    stall, top = STALL_NM * LEG_REDUCTION[joint], robot.max_speed[index]
    speeds = []
    for speed in _servo_step(robot, model, data, joint, target, 1.0):  # the step's forces came at this speed
        force = data.actuator_force[index]
        torque = force - damping * speed  # motor torque at the joint (damping = back-EMF)
        assert abs(force) <= robot.force_limit[index] + 1e-9
        if torque * speed > 0:  # driving: under the line that ends at max speed
            assert abs(torque) <= robot.force_limit[index] * (1 - abs(speed) / top) + 1e-9
            assert abs(torque) <= stall * (1 - abs(speed) / (NO_LOAD_RAD_S / LEG_REDUCTION[joint]))
        speeds.append(abs(data.qvel[dof]))
    assert 5.0 < max(speeds) <= top
    assert data.qpos[model.joint(joint).qposadr[0]] == pytest.approx(target, abs=0.06)


def test_limit_targets_clips_to_range_and_slews():
    from gaitgen.robots import DEFAULT_ROBOT, load

    robot = load(DEFAULT_ROBOT)
    far = robot.ctrl_high + 1.0
    once = robot.limit_targets(far, robot.stand_ctrl)
    assert np.all(np.abs(once - robot.stand_ctrl) <= robot.max_speed * 0.01 + 1e-12)
    settled = robot.stand_ctrl
    for _ in range(1000):
        settled = robot.limit_targets(far, settled)
    assert np.allclose(settled, robot.ctrl_high)


def test_exported_mjcf_reloads_into_an_equal_model(robot, tmp_path, capsys):
    path = tmp_path / "nao.xml"
    assert main(["model", "--export", str(path), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["dof"] == 21 and summary["mass_kg"] == pytest.approx(5.305, rel=0.005)
    assert [j["name"] for j in summary["joints"]] == [robot.model.actuator(i).name for i in range(21)]
    loaded = mujoco.MjModel.from_xml_path(str(path))
    assert (loaded.nq, loaded.nv, loaded.nu) == (robot.model.nq, robot.model.nv, robot.model.nu)
    assert np.allclose(loaded.body_mass, robot.model.body_mass)
    assert np.allclose(loaded.key_qpos, robot.model.key_qpos)


def test_stand_command_json(capsys):
    assert main(["stand", "--seconds", "2", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["fell"] is False
    assert {"min_torso_height_m", "drift_m", "foot_force_over_weight"} <= report.keys()


def test_snapshot_writes_a_png(tmp_path):
    path = tmp_path / "nao.png"
    assert main(["snapshot", "--out", str(path)]) == 0
    import imageio.v3 as iio

    image = iio.imread(path)
    assert image.shape == (480, 640, 3)
    assert image.std() > 10  # not a blank frame


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["stand", "--seconds", "-1"], "--seconds"),
        (["stand", "--seconds", "abc"], "--seconds"),
        (["model", "--export", "/nonexistent-dir/nao.xml"], "/nonexistent-dir"),
        (["snapshot", "--out", "picture.jpg"], "png"),
        (["nonsense"], "nonsense"),
        (["view"], "display"),
    ],
)
def test_bad_arguments_exit_2_with_one_line(argv, needle, capsys, monkeypatch, tmp_path):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err
    assert list(tmp_path.iterdir()) == []
