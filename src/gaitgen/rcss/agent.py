"""A generic agent loop: position targets from a callback, PD gains fixed per joint, the torso tracked.

The server's cycle is 20 ms of simulated time: MuJoCo steps of 5 ms (the soccer world's
`<option timestep="0.005">`), 4 substeps per cycle (`BaseSimulation.n_substeps`). Each cycle the
agent gets one perception and answers with one message. In the server's default (parallel) loop
the answer is applied one cycle later than the perception it answers (perception k is sent before
step k, which applies the answer to perception k - 1): a 20 ms sensor-to-motor latency, as on the
competition server. `spawn_server(sequential=True)` removes it.

`drive` sends `(joint q 0 kp kd 0)` for every joint `step` returns, every cycle, and measures
what gaitgen scores: the torso's ground-truth track (the robot file's `torso_pos` framepos
sensor), a fall (torso height below `fall_fraction` of its height at the start; the T1 stands at
0.67 m, lies at about 0.2 m; the referee calls under 0.25 m "not standing") and the planar
distance from the first to the last position.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from gaitgen.errors import UsageError
from gaitgen.rcss.link import RcssLink
from gaitgen.rcss.perception import Perception

CYCLE_S = 0.02  # one agent cycle: 4 physics steps of 5 ms
FALL_FRACTION = 0.5


@dataclass(frozen=True)
class Episode:
    """What one `drive` measured; row i of `torso` is the torso position at `times[i]`."""

    times: np.ndarray  # s since the first perception (server time, 0.01 s resolution)
    torso: np.ndarray  # (n, 3) m, world frame
    fell: bool
    fell_at: float | None  # s since the start, the first cycle below the fall height
    start_time: float  # the server's time at the first perception
    cycles: int  # answered perceptions

    @property
    def start(self) -> np.ndarray:
        return self.torso[0]

    @property
    def end(self) -> np.ndarray:
        return self.torso[-1]

    @property
    def distance_m(self) -> float:
        """Planar (x, y) distance between the start and the end position."""
        return float(np.hypot(*(self.end[:2] - self.start[:2])))


def drive(
    link: RcssLink,
    step: Callable[[Perception], Mapping[str, float]],
    seconds: float,
    kp: Mapping[str, float],
    kd: Mapping[str, float],
    *,
    fall_fraction: float = FALL_FRACTION,
    stop_on_fall: bool = False,
) -> Episode:
    """Drive the robot for `seconds` of server time (rounded to whole 20 ms cycles).

    `step(perception)` returns position targets (rad) by joint name; each needs a `kp` and a `kd`.
    The loop leaves the last perception unanswered (the link's next `perceive` returns it), so
    another `drive` or a `place` can follow on the same link; the last commands stay in force.
    """
    if not (isinstance(seconds, (int, float)) and math.isfinite(seconds) and seconds > 0):
        raise UsageError(f"drive for how long? {seconds!r} is not a positive number of seconds")
    if not 0 < fall_fraction < 1:
        raise UsageError(f"fall_fraction {fall_fraction!r}: between 0 and 1 (of the start height)")
    cycles = max(1, round(seconds / CYCLE_S))
    perception = link.perceive()
    joint_map = link.joint_map
    assert joint_map is not None  # perceive() raised otherwise
    for joint in [*kp, *kd]:
        joint_map.actuator(joint)  # an unknown name is a UsageError naming the robot's joints
    start = _torso(perception)
    t0, fall_height = perception.time, fall_fraction * start[2]
    times, track = [0.0], [start]
    fell_at: float | None = None
    done = 0
    for _ in range(cycles):
        targets = step(perception)
        missing = sorted(j for j in targets if j not in kp or j not in kd)
        if missing:
            raise UsageError(f"no kp/kd for the joints {', '.join(missing)}")
        link.act({j: (float(q), 0.0, float(kp[j]), float(kd[j]), 0.0) for j, q in targets.items()})
        link.sync()
        done += 1
        perception = link.perceive()
        pos = _torso(perception)
        times.append(round(perception.time - t0, 6))
        track.append(pos)
        if fell_at is None and pos[2] < fall_height:
            fell_at = times[-1]
            if stop_on_fall:
                break
    return Episode(np.array(times), np.array(track), fell_at is not None, fell_at, t0, done)


def _torso(perception: Perception) -> tuple[float, float, float]:
    if perception.torso_pos is None:
        raise UsageError("the robot sends no position (no framepos sensor in its robot file): nothing to measure")
    return perception.torso_pos
