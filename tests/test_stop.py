"""A gait's soft stop (deploy's, before it rests): from any phase of the walk the robot comes to stand.

The tests' walk runs 9.5-10.5 s in naoqi-sim's own physics (`SimNao`, stepped here without the
real-time clock, so every run is exact) and then stops softly, as deploy does. Each command lands
before its tick or, as over a real transport now and then, after it (the side flips on 2 % of the
ticks, from the run's seed). Over seeds 0-99, with the swing and the posture faded together over
2 s, 16 of the 98 stops of a walk still on its feet fell forward as the fade ended (it kept too much
of its speed); with the posture home in 1.5 s, 2 (one of them already tipping as it began). The test
runs seeds 40-59 (8 falls before): at most one may fall, each other one stands at the stand pose as
the stop ends, no joint moving faster than in the walk before it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gaitgen.control.gait import STOP_POSTURE_S, STOP_S
from gaitgen.naoqi.deploy import gait_job
from gaitgen.naoqi.plan import make_plan
from gaitgen.naoqi.simulator import SimNao
from gaitgen.results import read_result

WALK = Path(__file__).parent / "data" / "frontal-walk.json"
SEEDS = range(40, 60)
FLIP = 0.02  # a tick's chance that the command's landing flips side (before / after the tick)


def _walk_and_stop(robot, seed: int) -> dict:
    """One run: whether it fell before or after its stop, the commands of the walk's last second
    and of the stop, and the stand pose."""
    rng = np.random.default_rng(seed)
    job = gait_job(make_plan(robot, read_result(WALK, robot.key), 10.0 + rng.uniform(-0.5, 0.5)))
    sim = SimNao(robot)
    sent = np.array(robot.joint_ids(job.joints))
    sim.pose_task(job.stand, 1.0)
    for _ in range(100 + rng.integers(0, 5)):
        sim.tick()
    walking, stopping, k, end, late = [], [], 0, None, bool(rng.integers(0, 2))
    fell_walking = False
    while end is None or k < end:
        if end is None and k >= job.ticks:
            end = k + int(round(job.controller.stop() / job.dt))
            fell_walking = sim.fell
        command = job.controller(k, None)[0][sent]
        (walking if end is None else stopping).append(command)
        late = late != (rng.random() < FLIP)
        if late:
            sim.tick()
        sim.set_angles(sent, command, 1.0)
        if not late:
            sim.tick()
        k += 1
    for _ in range(200):
        sim.tick()
    return {"fell_walking": fell_walking, "fell": sim.fell, "walking": np.array(walking[-100:]),
            "stopping": np.array(stopping), "stand": job.stand[sent]}


def test_a_soft_stop_from_any_phase_stands_without_a_fall(robot) -> None:
    assert STOP_POSTURE_S < STOP_S  # the posture goes home first, the swing after it
    runs = {seed: _walk_and_stop(robot, seed) for seed in SEEDS}
    stopped = {seed: run for seed, run in runs.items() if not run["fell_walking"]}
    assert len(stopped) >= len(SEEDS) - 2  # the walk itself now and then falls under the flips: not the stop's
    fell = [seed for seed, run in stopped.items() if run["fell"]]
    assert len(fell) <= 1, f"stops that fell: seeds {fell}"
    for seed, run in stopped.items():
        if seed in fell:
            continue
        assert np.allclose(run["stopping"][-1], run["stand"], atol=1e-3)  # at the stand pose as the stop ends
        walking = np.abs(np.diff(run["walking"], axis=0)).max(axis=0)
        steps = np.abs(np.diff(np.concatenate([run["walking"], run["stopping"]]), axis=0)).max(axis=0)
        assert (steps <= walking + 1e-3).all()  # no jump: no joint moves faster than it walked
