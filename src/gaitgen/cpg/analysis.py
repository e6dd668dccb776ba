"""Measuring rhythmic signals (CPG outputs or simulated joint angles): amplitude, period, phase lag.

Phases come from upward crossings of the signal's midrange ((max + min) / 2), i.e. phase 0 of the
sin convention. That needs no velocity and no assumption that the wave is a pure sinusoid, so it
works the same on a joint angle recorded from the simulator; the midrange, unlike the mean, does
not depend on where a window cuts the cycle.
"""

from __future__ import annotations

import numpy as np


def wrap(angle: np.ndarray | float) -> np.ndarray:
    """Angle(s) wrapped to (-pi, pi]."""
    return np.pi - np.mod(np.pi - np.asarray(angle, dtype=float), 2.0 * np.pi)


def upward_crossings(signal: np.ndarray, dt: float) -> np.ndarray:
    """Times (s after the first sample) where the signal rises through its midrange, linearly interpolated."""
    signal = np.asarray(signal, dtype=float)
    centred = signal - (signal.max() + signal.min()) / 2.0
    k = np.flatnonzero((centred[:-1] < 0) & (centred[1:] >= 0))
    return (k + centred[k] / (centred[k] - centred[k + 1])) * dt


def mean_period(signal: np.ndarray, dt: float) -> float:
    times = upward_crossings(signal, dt)
    if times.size < 2:
        raise ValueError("period: the signal has fewer than two upward crossings")
    return float(np.diff(times).mean())


def amplitude(signal: np.ndarray) -> float:
    """Half the peak-to-peak swing."""
    return float(np.ptp(signal) / 2.0)


def phase_differences(x_i: np.ndarray, x_j: np.ndarray, dt: float) -> np.ndarray:
    """phase_i - phase_j in (-pi, pi], once for each upward crossing of x_i that x_j follows."""
    t_i, t_j = upward_crossings(x_i, dt), upward_crossings(x_j, dt)
    period = mean_period(x_i, dt)
    following = np.searchsorted(t_j, t_i)
    has_follower = following < t_j.size
    lag = t_j[following[has_follower]] - t_i[has_follower]
    return wrap(2.0 * np.pi * lag / period)


def phase_difference(x_i: np.ndarray, x_j: np.ndarray, dt: float) -> float:
    """The circular mean of `phase_differences`: one number for a locked pair."""
    differences = phase_differences(x_i, x_j, dt)
    if differences.size == 0:
        raise ValueError("phase difference: no crossing of the first signal is followed by one of the second")
    return float(np.angle(np.exp(1j * differences).mean()))
