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
