"""Joints by role: what a gait file names, so that one gait file runs on any biped.

A role is a side and a function: `left_hip_pitch`, `right_knee`, ... Every robot maps each leg
role to one of its joints (the Nao's table below; an MJCF robot's role map, `robots.rolemap`);
the arm roles are optional. A role's joint must bend the Nao's way: hip pitch negative lifts
the thigh forward, knee positive bends it, ankle pitch negative lifts the toes, rolls positive
move the left leg outward (so the right leg's rolls mirror with opposite sign, `network.flip`).
"""

from __future__ import annotations

SIDES = ("left", "right")
LEG = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
ARM = ("shoulder_pitch", "shoulder_roll")
LEG_ROLES = tuple(f"{side}_{part}" for side in SIDES for part in LEG)
ROLES = LEG_ROLES + tuple(f"{side}_{part}" for side in SIDES for part in ARM)

NAO_ROLES = {
    f"{side}_{part}": f"{prefix}{joint}"
    for side, prefix in zip(SIDES, "LR")
    for part, joint in zip(LEG + ARM, ("HipYawPitch", "HipRoll", "HipPitch", "KneePitch", "AnklePitch", "AnkleRoll",
                                       "ShoulderPitch", "ShoulderRoll"))
}
