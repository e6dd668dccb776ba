"""What a controller sees of the readings: delayed and noisy, as on the robot.

    stream = SensorStream(keys, SensorNoise(gyro_rad_s=0.01), delay_ticks=1, seed=0)
    seen = stream.tick(values)                       # what a controller sees this tick

The real robot's values arrive one DCM cycle late and carry noise: `SensorStream` adds both.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitgen.sensing.sensors import Sensors


@dataclass(frozen=True)
class SensorNoise:
    """Standard deviations of Gaussian noise per kind of reading (0: exact)."""

    joint_rad: float = 0.0
    fsr_kg: float = 0.0
    angle_rad: float = 0.0
    gyro_rad_s: float = 0.0
    accel_m_s2: float = 0.0


class SensorStream:
    """What a controller sees each tick: the readings of `delay_ticks` ticks ago, with noise.

    Before the first readings have come through, the first reading is seen (a robot that just
    woke up reports its standing values). Noise comes from the stream's own Generator.
    """

    def __init__(self, sensors: Sensors, noise: SensorNoise = SensorNoise(), delay_ticks: int = 1,
                 seed: int = 0) -> None:
        if delay_ticks < 0:
            raise ValueError(f"delay_ticks must be >= 0, got {delay_ticks}")
        self.delay_ticks = delay_ticks
        self._rng = np.random.default_rng(seed)
        self._sigma = _sigma_per_key(sensors.keys, noise)
        self._queue: list[np.ndarray] = []

    def tick(self, values: np.ndarray) -> np.ndarray:
        self._queue.append(np.array(values, dtype=float))
        if len(self._queue) > self.delay_ticks + 1:
            self._queue.pop(0)
        seen = self._queue[0]
        if self._sigma.any():
            seen = seen + self._rng.normal(0.0, 1.0, seen.shape) * self._sigma
        return seen


def _sigma_per_key(keys: tuple[str, ...], noise: SensorNoise) -> np.ndarray:
    def sigma(key: str) -> float:
        if key.endswith("/Position/Sensor/Value"):
            return noise.joint_rad
        if "/FSR/" in key:
            return noise.fsr_kg
        if "/InertialSensor/Angle" in key:
            return noise.angle_rad
        if "/InertialSensor/Gyroscope" in key:
            return noise.gyro_rad_s
        return noise.accel_m_s2

    return np.array([sigma(key) for key in keys])
