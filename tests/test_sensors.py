"""The Nao's sensors under their ALMemory names: known poses give known readings; delay and noise."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from gaitgen.sensing.keys import ODOMETRY_KEYS, fsr_key, inertial_key, joint_key
from gaitgen.sensing.posture import lean_direction, tilt
from gaitgen.sensing.sensors import Sensors
from gaitgen.sensing.stream import SensorNoise, SensorStream


@pytest.fixture(scope="module")
def sensors(robot):
    return Sensors(robot)


def _standing(robot, seconds: float = 1.0) -> mujoco.MjData:
    data = robot.new_data()
    data.ctrl[:] = robot.stand_ctrl
    for _ in range(int(seconds / robot.model.opt.timestep)):
        mujoco.mj_step(robot.model, data)
    return data


def test_standing_the_feet_carry_the_weight_and_the_torso_is_still(robot, sensors):
    data = _standing(robot)
    values = sensors.read(data)
    read = lambda key: values[sensors.index[key]]  # noqa: E731
    mass = mujoco.mj_getTotalmass(robot.model)
    left, right = read(fsr_key("LFoot", "TotalWeight")), read(fsr_key("RFoot", "TotalWeight"))
    assert left + right == pytest.approx(mass, rel=0.01)
    assert left == pytest.approx(right, rel=0.05)
    cells = [read(fsr_key("LFoot", c)) for c in ("FrontLeft", "FrontRight", "RearLeft", "RearRight")]
    assert sum(cells) == pytest.approx(left) and min(cells) > 0
    assert abs(read(inertial_key("AngleX"))) < 1e-3
    assert read(inertial_key("AngleY")) == pytest.approx(float(tilt(data.qpos[3:7])), abs=1e-4)  # leaning forward > 0 (tilt: roll is ~0)
    assert np.abs([read(inertial_key(f"Gyroscope{a}")) for a in "XYZ"]).max() < 1e-2
    accel = np.array([read(inertial_key(f"Accelerometer{a}")) for a in "XYZ"])
    assert np.linalg.norm(accel) == pytest.approx(9.81, rel=0.01)
    assert read(joint_key("LKneePitch")) == pytest.approx(data.qpos[robot.model.joint("LKneePitch").qposadr[0]])
    assert len(sensors.keys) == 22 + 10 + 9 + 3  # joints, FSR, inertial, the pose on the floor
    pose = [read(key) for key in ODOMETRY_KEYS]
    assert pose[:2] == pytest.approx(data.qpos[0:2]) and abs(pose[2]) < 1e-3


def test_a_rolled_torso_in_the_air_reads_its_roll_and_nothing_on_the_feet(robot, sensors):
    data = robot.new_data()
    data.qpos[2] += 0.5
    roll = 0.3
    data.qpos[3:7] = [np.cos(roll / 2), np.sin(roll / 2), 0.0, 0.0]
    mujoco.mj_forward(robot.model, data)
    values = sensors.read(data)
    angles = sensors.select(values, [inertial_key("AngleX"), inertial_key("AngleY"), inertial_key("AngleZ")])
    np.testing.assert_allclose(angles, [roll, 0.0, 0.0], atol=1e-9)
    assert sensors.select(values, [fsr_key("LFoot", "TotalWeight"), fsr_key("RFoot", "TotalWeight")]).max() == 0.0
    with pytest.raises(KeyError, match="Device/SubDeviceList/LToe"):
        sensors.select(values, [joint_key("LToe")])


def test_the_stream_delays_by_one_tick_and_adds_noise_of_the_given_size(sensors):
    stream = SensorStream(sensors, delay_ticks=1)
    first, second = np.zeros(len(sensors.keys)), np.ones(len(sensors.keys))
    assert np.array_equal(stream.tick(first), first)
    assert np.array_equal(stream.tick(second), first)  # one tick late
    assert np.array_equal(stream.tick(second), second)
    noisy = SensorStream(sensors, SensorNoise(gyro_rad_s=0.05), delay_ticks=0, seed=3)
    samples = np.array([noisy.tick(first) for _ in range(4000)])
    gyro = sensors.index[inertial_key("GyroscopeY")]
    assert samples[:, gyro].std() == pytest.approx(0.05, rel=0.05)
    assert samples[:, sensors.index[joint_key("LKneePitch")]].std() == 0.0
    again = SensorStream(sensors, SensorNoise(gyro_rad_s=0.05), delay_ticks=0, seed=3)
    assert np.array_equal(again.tick(first), samples[0])  # the same seed, the same noise


def test_a_closed_loop_computes_only_the_parts_its_keys_need_and_those_exactly(robot) -> None:
    """`StateSensors.read(..., parts)`: the columns of the asked parts equal a full read's; the
    parts of a reflex gait's keys are the torso, the gyroscope and the feet, not the joints."""
    from gaitgen.sensing.state import PARTS, StateSensors, touch_model
    from gaitgen.sim.state import initial_states

    model = touch_model(robot)
    reader = StateSensors(robot, model)
    states = initial_states(robot, 3)
    rng = np.random.default_rng(0)
    states[:, 1 + 7 : 1 + model.nq] += rng.normal(0.0, 0.1, (3, model.nq - 7))  # joints off the stand pose
    states[:, 1 + model.nq : 1 + model.nq + 6] = rng.normal(0.0, 0.5, (3, 6))  # the torso moving
    touch = rng.random((3, model.nsensordata)) * 20.0
    full = reader.read(states, touch)
    keys = (inertial_key("AngleX"), inertial_key("GyroscopeY"), fsr_key("LFoot", "TotalWeight"))
    parts = reader.parts_of(keys)
    assert parts == {"torso", "gyro", "feet"} and parts < PARTS
    some = reader.read(states, touch, parts)
    columns = [reader.index[key] for key in keys]
    assert np.array_equal(some[:, columns], full[:, columns])
    assert np.array_equal(reader.read(states, touch, PARTS), full)


def _quat(axis: str, angle: float) -> np.ndarray:
    half = 0.5 * angle
    return np.array([np.cos(half), *(np.sin(half) * np.eye(3)["xyz".index(axis)])])


def _times(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.empty(4)
    mujoco.mju_mulQuat(out, a, b)
    return out


@pytest.mark.parametrize("yaw", [0.0, 1.2, -2.9])
def test_a_fall_s_direction_is_the_torso_s_lean_in_its_own_heading(yaw) -> None:
    """Pitched about y the torso's top goes forward, rolled about x to the right; the same lean seen
    from any heading (the robot turned first) is the same direction."""
    facing = _quat("z", yaw)
    for axis, angle, way in (("y", 0.8, "forward"), ("y", -0.8, "backward"), ("x", 0.8, "right"), ("x", -0.8, "left")):
        assert lean_direction(_times(facing, _quat(axis, angle))) == way
