"""How well a walk engine followed its command schedule: velocities in the robot's own frame over a
window of each segment, against what the segment commanded.

The measured velocity over a window is the torso's floor displacement, each physics step's turned
into the heading of that step (so a curve counts as forward travel, not as a chord), divided by
the window's length; the yaw rate is the heading change over it (unwrapped). The fitness of a
schedule is, per segment, exp(-sum(((v - c) / sigma)^2)) over its steady part (from the gait's
`[command] score_after_s`, SETTLE_S unless it says, after the change to its end) less what
standing still would score there, exp(-sum((c / sigma)^2)), so standing scores 0 and walking the
wrong way less: averaged over the segments that ask to move (a stop request fades the stepping out
whatever the genes, so it is no measure of them; a fall in it still costs), a segment the robot
fell in scoring 0, times the share of the episode it stood.
"""

from __future__ import annotations

import numpy as np

from gaitgen.gaits.command import CommandBox
from gaitgen.sensing.posture import heading_track

SETTLE_S = CommandBox.score_after_s  # unscored after a change (the box's default): the engine's slew and a step or two
MIN_WINDOW_S = 0.5  # a shorter steady part (a schedule's cut-off last segment) is not scored


def windows(schedule, end_s: float, lead_s: float) -> list[tuple[int, float, float]]:
    """(segment, start, end) of each segment's scored window: from `lead_s` after it begins, or its
    last `-lead_s` seconds for a negative lead; windows shorter than MIN_WINDOW_S are left out."""
    out = []
    for k, segment in enumerate(schedule):
        begin = float(segment[0])
        finish = min(float(schedule[k + 1][0]) if k + 1 < len(schedule) else end_s, end_s)
        start = begin + lead_s if lead_s >= 0 else max(begin, finish + lead_s)
        if finish - start >= MIN_WINDOW_S - 1e-9:
            out.append((k, start, finish))
    return out


def measured(traj, spans: list[tuple[int, float, float]]) -> tuple[np.ndarray, np.ndarray]:
    """Velocities (rows, windows, 3) in the robot's frame over each window, and whether the row was
    standing through it (rows, windows)."""
    dt = traj.timestep
    torso = traj.torso
    rows, steps, _ = torso.shape
    track = heading_track(traj.start[3:7], torso[:, :, 3:7])[:, 1:]  # heading after each step
    step = np.diff(torso[:, :, :2], axis=1, prepend=np.broadcast_to(traj.start[:2], (rows, 1, 2)))
    cos, sin = np.cos(track), np.sin(track)
    forward = cos * step[..., 0] + sin * step[..., 1]
    left = -sin * step[..., 0] + cos * step[..., 1]
    velocity = np.zeros((rows, len(spans), 3))
    standing = np.zeros((rows, len(spans)), dtype=bool)
    for w, (_, start, finish) in enumerate(spans):
        a, b = int(round(start / dt)), min(int(round(finish / dt)), steps)
        length = max((b - a) * dt, dt)
        velocity[:, w, 0] = forward[:, a:b].sum(axis=1) / length
        velocity[:, w, 1] = left[:, a:b].sum(axis=1) / length
        velocity[:, w, 2] = (track[:, b - 1] - track[:, max(a - 1, 0)]) / length
        standing[:, w] = (traj.fall_step < 0) | (traj.fall_step >= b)
    finite = np.isfinite(velocity).all(axis=2)
    return np.where(finite[..., None], velocity, 0.0), standing & finite


def tracking_fitness(traj, schedule, sigma, standing_share: np.ndarray, after_s: float = SETTLE_S) -> np.ndarray:
    """The schedule's tracking fitness of every row (rows,), in [-1, 1]: 0 for standing still; each
    segment scored from `after_s` after its change."""
    end_s = traj.torso.shape[1] * traj.timestep
    spans = [s for s in windows(schedule, end_s, after_s) if any(schedule[s[0]][1:])]
    if not spans:
        return np.zeros(traj.torso.shape[0])
    velocity, standing = measured(traj, spans)
    wanted = np.array([schedule[k][1:] for k, _, _ in spans], dtype=float)
    sigma = np.asarray(sigma, dtype=float)
    error = (((velocity - wanted[None]) / sigma) ** 2).sum(axis=2)
    still = np.exp(-((wanted / sigma) ** 2).sum(axis=1))
    return np.where(standing, np.exp(-error) - still[None], 0.0).mean(axis=1) * standing_share
