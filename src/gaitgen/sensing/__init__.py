"""Sensing: one vocabulary of readings (NAOqi's names), read from MuJoCo states and sensors, delayed and noised, and the torso's posture and the fall rule."""
