"""The sensor vocabulary: every reading under the name the real Nao's ALMemory gives it.

Keys and units are NAOqi's, so a closed-loop gait reads the same numbers from MuJoCo, from
PyBullet and, over `qi`, from ALMemory on the robot:
- `Device/SubDeviceList/<Joint>/Position/Sensor/Value`: joint angle (rad);
- `Device/SubDeviceList/{L,R}Foot/FSR/{FrontLeft,FrontRight,RearLeft,RearRight}/Sensor/Value`:
  the force on each sole cell in kg, and `.../FSR/TotalWeight/Sensor/Value` their sum;
- `Device/SubDeviceList/InertialSensor/{AngleX,AngleY,AngleZ}/Sensor/Value`: torso roll, pitch
  (positive leaning forward) and yaw (rad); `Gyroscope{X,Y,Z}` (rad/s, torso frame);
  `Accelerometer{X,Y,Z}` (m/s², torso frame).
"""

from __future__ import annotations

from gaitgen.robots import RobotModel

DEVICE = "Device/SubDeviceList"
FSR_CELLS = {"FL": "FrontLeft", "FR": "FrontRight", "RL": "RearLeft", "RR": "RearRight"}


def joint_key(joint: str) -> str:
    return f"{DEVICE}/{joint}/Position/Sensor/Value"


def inertial_key(name: str) -> str:
    return f"{DEVICE}/InertialSensor/{name}/Sensor/Value"


def fsr_key(foot: str, cell: str) -> str:
    """foot "LFoot" / "RFoot"; cell FrontLeft ... RearRight or TotalWeight."""
    return f"{DEVICE}/{foot}/FSR/{cell}/Sensor/Value"


FALL_KEY = "gaitgen/Fallen"  # not a NAOqi key: naoqi-sim's fall flag (the robot's own is ALMotion's robotIsFallen)
# not ALMemory keys: the robot's pose on the floor (m, m, rad), what ALMotion.getRobotPosition(True) gives on the
# robot; a walk engine's goal planner (moveTo, drive --goto) steers by it
ODOMETRY_KEYS = ("gaitgen/RobotPosition/X", "gaitgen/RobotPosition/Y", "gaitgen/RobotPosition/Theta")


def sensor_keys(robot: RobotModel, accelerometer: bool = True) -> tuple[str, ...]:
    """Every reading of `robot`, in the one order every reader fills (MuJoCo's sensors, states, a race
    scene, PyBullet): the hinges' angles, each foot's FSR cells and their total, the torso angles,
    the gyroscope and, where it is read, the accelerometer."""
    keys = [joint_key(j.name) for j in robot.biped.hinges]
    for side, foot in zip(("LFoot", "RFoot"), robot.biped.feet):
        keys += [fsr_key(side, FSR_CELLS[name[-2:]]) for name, _, _ in foot.fsr] + [fsr_key(side, "TotalWeight")]
    keys += [inertial_key(f"Angle{a}") for a in "XYZ"] + [inertial_key(f"Gyroscope{a}") for a in "XYZ"]
    if accelerometer:
        keys += [inertial_key(f"Accelerometer{a}") for a in "XYZ"]
    return tuple(keys)
