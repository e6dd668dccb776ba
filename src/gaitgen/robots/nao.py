"""The Aldebaran Nao H25 (RoboCup edition, 21 DoF) as data: the published link masses, centres of
mass, inertias, joint origins, limits and motor figures (docs/design.md, "The robot"), with
simple collision shapes chosen here."""

from __future__ import annotations

from gaitgen.robots.biped import Biped, Foot, Joint, Link, Physics, Shape
from gaitgen.robots.roles import NAO_ROLES
from gaitgen.robots.servo import ServoSettings

_GREY = (0.8, 0.8, 0.82, 1.0)
_BLUE = (0.25, 0.45, 0.85, 1.0)


def _capsule_down(length: float, radius: float, start: float = 0.0, rgba=_GREY) -> Shape:
    return Shape("capsule", (radius,), fromto=(0, 0, -start, 0, 0, -length), rgba=rgba)


def _capsule_forward(length: float, radius: float, start: float = 0.0, rgba=_GREY) -> Shape:
    return Shape("capsule", (radius,), fromto=(start, 0, 0, length, 0, 0), rgba=rgba)


# name, mass kg, CoM (link frame), inertia about CoM (Ixx Iyy Izz Ixy Ixz Iyz)
_LINKS: tuple[tuple[str, float, tuple, tuple, tuple[Shape, ...]], ...] = (
    ("torso", 1.04956, (-0.00413, 0.0, 0.04342), (3.084e-03, 2.884e-03, 1.592e-03, 1.431e-05, -3.302e-05, -2.708e-05),
     (Shape("box", (0.045, 0.06, 0.075), pos=(-0.01, 0.0, 0.035), rgba=_BLUE),)),
    ("Neck", 0.07842, (-0.00001, 0.0, -0.02742), (1.603e-05, 1.704e-05, 5.534e-06, 1.570e-09, 3.163e-09, -5.295e-08), ()),
    ("Head", 0.60533, (-0.00112, 0.0, 0.05258), (9.578e-04, 8.168e-04, 9.850e-04, 8.788e-06, 5.337e-06, -2.996e-05),
     (Shape("sphere", (0.065,), pos=(0.0, 0.0, 0.055)),)),
    ("LShoulder", 0.09304, (-0.00165, -0.02663, 0.00014), (1.830e-05, 1.390e-05, 2.019e-05, 2.060e-06, 1.888e-09, -3.666e-07), ()),
    ("LBicep", 0.15777, (0.02455, 0.00563, 0.00330), (8.718e-05, 2.747e-04, 2.418e-04, -2.534e-05, -1.421e-05, 4.714e-07),
     (_capsule_forward(0.085, 0.028),)),
    ("LElbow", 0.06483, (-0.02744, 0.0, -0.00014), (5.596e-06, 2.662e-05, 2.763e-05, 4.210e-09, 2.922e-07, -1.840e-09), ()),
    ("LForeArm", 0.07761, (0.02556, 0.00281, 0.00076), (2.467e-05, 3.838e-05, 3.597e-05, 3.232e-06, 1.582e-06, 1.392e-07),
     (_capsule_forward(0.05, 0.025),)),
    ("l_wrist", 0.18533, (0.03434, -0.00088, 0.00308), (6.865e-05, 1.358e-04, 1.332e-04, 1.155e-07, -2.873e-06, 2.675e-06),
     (_capsule_forward(0.06, 0.022),)),
    ("RShoulder", 0.09304, (-0.00165, 0.02663, 0.00014), (1.830e-05, 1.390e-05, 2.019e-05, -2.060e-06, 1.888e-09, 3.666e-07), ()),
    ("RBicep", 0.15777, (0.02455, -0.00563, 0.00330), (1.034e-04, 2.708e-04, 2.545e-04, 5.488e-05, -1.326e-05, 9.167e-06),
     (_capsule_forward(0.085, 0.028),)),
    ("RElbow", 0.06483, (-0.02744, 0.0, -0.00014), (5.596e-06, 2.662e-05, 2.763e-05, 4.210e-09, 2.922e-07, -1.840e-09), ()),
    ("RForeArm", 0.07761, (0.02556, -0.00281, 0.00076), (2.473e-05, 3.847e-05, 3.593e-05, -3.242e-06, 9.065e-07, -1.388e-07),
     (_capsule_forward(0.05, 0.025),)),
    ("r_wrist", 0.18533, (0.03434, 0.00088, 0.00308), (6.865e-05, 1.358e-04, 1.332e-04, 1.132e-05, -2.873e-06, 3.680e-06),
     (_capsule_forward(0.06, 0.022),)),
    ("LPelvis", 0.06981, (-0.00781, -0.01114, 0.02661), (2.341e-05, 4.764e-05, 4.970e-05, 1.079e-06, -1.760e-06, 2.761e-06), ()),
    ("LHip", 0.14053, (-0.01549, 0.00029, -0.00515), (2.384e-05, 6.082e-05, 5.437e-05, -6.536e-07, 7.129e-06, -2.141e-07), ()),
    ("LThigh", 0.38968, (0.00138, 0.00221, -0.05373), (5.098e-04, 4.654e-04, 3.011e-04, 2.113e-06, 5.641e-05, -7.910e-06),
     (_capsule_down(0.085, 0.03, 0.015),)),
    ("LTibia", 0.30142, (0.00453, 0.00225, -0.04936), (4.462e-04, 3.881e-04, 1.855e-04, 3.706e-06, -3.090e-05, 6.020e-06),
     (_capsule_down(0.085, 0.028, 0.015),)),
    ("LAnklePitch", 0.13416, (0.00045, 0.00029, 0.00685), (3.220e-05, 6.794e-05, 5.483e-05, -8.832e-09, 4.275e-06, 2.848e-07), ()),
    ("l_ankle", 0.17184, (0.02542, 0.00330, -0.03239), (8.729e-05, 3.530e-04, 4.128e-04, 8.719e-06, -2.106e-06, 3.735e-07), ()),
    ("RPelvis", 0.06981, (-0.00781, 0.01114, 0.02661), (3.188e-05, 5.184e-05, 5.397e-05, -1.072e-06, -1.773e-06, -7.007e-06), ()),
    ("RHip", 0.14053, (-0.01549, -0.00029, -0.00515), (2.385e-05, 6.082e-05, 5.437e-05, 6.121e-07, 7.102e-06, 2.124e-07), ()),
    ("RThigh", 0.38968, (0.00138, -0.00221, -0.05373), (5.106e-04, 4.665e-04, 3.013e-04, -2.028e-06, 5.699e-05, 7.096e-06),
     (_capsule_down(0.085, 0.03, 0.015),)),
    ("RTibia", 0.30142, (0.00453, -0.00225, -0.04936), (4.469e-04, 3.877e-04, 1.837e-04, -3.969e-06, -3.940e-05, -5.000e-06),
     (_capsule_down(0.085, 0.028, 0.015),)),
    ("RAnklePitch", 0.13416, (0.00045, -0.00029, 0.00685), (3.220e-05, 6.799e-05, 5.487e-05, 4.683e-08, 4.288e-06, -2.711e-07), ()),
    ("r_ankle", 0.17184, (0.02542, -0.00330, -0.03239), (8.715e-05, 3.522e-04, 4.121e-04, -8.540e-06, -2.352e-06, -4.817e-07), ()),
)

_Y, _X, _Z = (0.0, 1.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0)
# Leg motors: Maxon RE-max 24, stall torque 59.5 mN m, reductions 130.85 (pitch joints) and
# 201.3 (roll joints and the hip yaw-pitch, which share the roll joints' limits).
_LEG_STALL = 0.0595
_PITCH = _LEG_STALL * 130.85  # N m at the joint
_ROLL = _LEG_STALL * 201.3
# name, parent, child, origin, axis, lower, upper, max torque, max speed, [stall torque at
# the joint] (parents first)
_JOINTS: tuple[tuple, ...] = (
    ("HeadYaw", "torso", "Neck", (0, 0, 0.1265), _Z, -2.0857, 2.0857, 1.547, 8.268),
    ("HeadPitch", "Neck", "Head", (0, 0, 0), _Y, -0.6720, 0.5149, 1.532, 7.194),
    ("LShoulderPitch", "torso", "LShoulder", (0, 0.098, 0.100), _Y, -2.0857, 2.0857, 1.329, 8.268),
    ("LShoulderRoll", "LShoulder", "LBicep", (0, 0, 0), _Z, -0.3142, 1.3264, 1.784, 7.194),
    ("LElbowYaw", "LBicep", "LElbow", (0.105, 0.015, 0), _X, -2.0857, 2.0857, 1.547, 8.268),
    ("LElbowRoll", "LElbow", "LForeArm", (0, 0, 0), _Z, -1.5446, -0.0349, 1.532, 7.194),
    ("RShoulderPitch", "torso", "RShoulder", (0, -0.098, 0.100), _Y, -2.0857, 2.0857, 1.329, 8.268),
    ("RShoulderRoll", "RShoulder", "RBicep", (0, 0, 0), _Z, -1.3264, 0.3142, 1.783, 7.194),
    ("RElbowYaw", "RBicep", "RElbow", (0.105, -0.015, 0), _X, -2.0857, 2.0857, 1.547, 8.268),
    ("RElbowRoll", "RElbow", "RForeArm", (0, 0, 0), _Z, 0.0349, 1.5446, 1.532, 7.194),
    ("LHipYawPitch", "torso", "LPelvis", (0, 0.050, -0.085), (0, 0.7071, -0.7071), -1.1453, 0.7407, 3.348, 4.162, _ROLL),
    ("LHipRoll", "LPelvis", "LHip", (0, 0, 0), _X, -0.3794, 0.7905, 3.348, 4.162, _ROLL),
    ("LHipPitch", "LHip", "LThigh", (0, 0, 0), _Y, -1.5359, 0.4840, 3.023, 6.402, _PITCH),
    ("LKneePitch", "LThigh", "LTibia", (0, 0, -0.100), _Y, -0.0923, 2.1126, 3.023, 6.402, _PITCH),
    ("LAnklePitch", "LTibia", "LAnklePitch", (0, 0, -0.1029), _Y, -1.1894, 0.9226, 3.023, 6.402, _PITCH),
    ("LAnkleRoll", "LAnklePitch", "l_ankle", (0, 0, 0), _X, -0.3978, 0.7690, 3.348, 4.162, _ROLL),
    ("RHipYawPitch", "torso", "RPelvis", (0, -0.050, -0.085), (0, 0.7071, 0.7071), -1.1453, 0.7407, 3.348, 4.162, _ROLL),
    ("RHipRoll", "RPelvis", "RHip", (0, 0, 0), _X, -0.7905, 0.3794, 3.348, 4.162, _ROLL),
    ("RHipPitch", "RHip", "RThigh", (0, 0, 0), _Y, -1.5359, 0.4840, 3.023, 6.402, _PITCH),
    ("RKneePitch", "RThigh", "RTibia", (0, 0, -0.100), _Y, -0.0923, 2.1126, 3.023, 6.402, _PITCH),
    ("RAnklePitch", "RTibia", "RAnklePitch", (0, 0, -0.1029), _Y, -1.1863, 0.9320, 3.023, 6.402, _PITCH),
    ("RAnkleRoll", "RAnklePitch", "r_ankle", (0, 0, 0), _X, -0.7690, 0.3978, 3.348, 4.162, _ROLL),
)
_FIXED = (
    ("LWrist", "LForeArm", "l_wrist", (0.05595, 0, 0)),
    ("RWrist", "RForeArm", "r_wrist", (0.05595, 0, 0)),
)

_SOLE = (0.16, 0.088, 0.015)  # length, width, thickness (m)
_SOLE_BOTTOM = -0.04511  # sole plane below the ankle frame
_SOLE_X = 0.025  # sole centre ahead of the ankle axis (from 0.055 behind to 0.105 ahead)


def _stand_pose() -> dict[str, float]:
    pose = {}
    for side, sign in (("L", 1.0), ("R", -1.0)):
        pose |= {
            f"{side}HipPitch": -0.45, f"{side}KneePitch": 0.70, f"{side}AnklePitch": -0.35,
            f"{side}ShoulderPitch": 1.4, f"{side}ShoulderRoll": 0.2 * sign, f"{side}ElbowRoll": -0.4 * sign,
            f"{side}ElbowYaw": -1.2 * sign,
        }
    return pose


NAO = Biped(
    name="nao-h25",
    root="torso",
    links=tuple(Link(n, m, c, i, s) for n, m, c, i, s in _LINKS),
    joints=tuple(Joint(*row) for row in _JOINTS) + tuple(Joint(*row, fixed=True) for row in _FIXED),
    feet=(
        Foot("l_ankle", _SOLE, (_SOLE_X, 0.0, _SOLE_BOTTOM), (
            ("LFsrFL", 0.07025, 0.0299), ("LFsrFR", 0.07025, -0.0231),
            ("LFsrRL", -0.03025, 0.0299), ("LFsrRR", -0.02965, -0.0191))),
        Foot("r_ankle", _SOLE, (_SOLE_X, 0.0, _SOLE_BOTTOM), (
            ("RFsrFL", 0.07025, 0.0231), ("RFsrFR", 0.07025, -0.0299),
            ("RFsrRL", -0.03025, 0.0191), ("RFsrRR", -0.02965, -0.0299))),
    ),
    servo=ServoSettings(kp=21.0, damping=1.08, armature=0.045, frictionloss=0.03),
    stand_pose=_stand_pose(),
    slaved={"RHipYawPitch": "LHipYawPitch"},
    imu_pos=(-0.008, 0.00606, 0.027),
    gyro_pos=(-0.008, 0.006, 0.029),
    physics=Physics(),
    roles=NAO_ROLES,
    description="Aldebaran Nao H25 (RoboCup edition), 21 DoF, built from its published link and joint data",
    credit="Aldebaran's published masses, inertias, joint origins and limits (docs/design.md, \"The robot\")",
)
