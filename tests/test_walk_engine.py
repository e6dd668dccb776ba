"""The walk engine without qi: its command box, schedules, continuity through abrupt commands, the
soft stop, the tracking fitness, and `gaitgen drive` on velocities, --random and --goto.

The shipped walk engine is evolved from time to time, so tracking is checked with thresholds a
decent engine meets, tight only where the engine's own code (not its genes) decides.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gaitgen.cpg.commanded import FEATURES, CommandedCPG
from gaitgen.drive.velocity import engine_of
from gaitgen.errors import UsageError
from gaitgen.gaits.command import AXES, CommandBox, command_at
from gaitgen.gaits.file import load_gait
from gaitgen.results import read_result
from gaitgen.sim.evaluate import world_ranges

ENGINE = "walk"  # the walk-engine result every test drives (a shipped name or a path)

ROOT = Path(__file__).resolve().parents[1]
# the walk gait shipped before the pitch reflexes and the worlds, after its 3-line header: the base of the variants
NOMINAL = (ROOT / "benchmarks" / "walk-nominal.toml").read_text().splitlines()[3:]
ENV = dict(os.environ, QI_LOG_LEVEL="silent")
BOX: CommandBox = load_gait("walk").command


def gaitgen(*args: str) -> list[str]:
    return [sys.executable, "-m", "gaitgen.cli", *args]


def run(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(gaitgen(*args), capture_output=True, text=True, env=ENV, cwd=ROOT, timeout=timeout,
                          check=False)


def drive_json(*args: str) -> dict:
    done = run("drive", *args, "--json", "--engine", ENGINE)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


# --- the command box ------------------------------------------------------------------------------

def _refusal(command) -> str:
    with pytest.raises(UsageError) as refused:
        BOX.check(command)
    message = str(refused.value)
    assert len(message.splitlines()) == 1, message
    return message


def test_check_refuses_what_the_engine_cannot_take_in_one_line_naming_the_axis() -> None:
    """A bad command is refused before it reaches the engine: NaN, 2 numbers, any axis past the box."""
    assert BOX.check([0.1, -0.05, 0.3]).tolist() == [0.1, -0.05, 0.3]
    assert BOX.check(BOX.high).tolist() == list(BOX.high)  # the box's corners are inside it
    assert "finite" in _refusal([float("nan"), 0.0, 0.0])
    assert "finite" in _refusal([0.0, 0.0, float("inf")])
    assert "3 numbers" in _refusal([0.1, 0.2])
    assert "3 numbers" in _refusal("fast")
    for k, axis in enumerate(AXES):
        for value in (BOX.low[k] - 0.01, BOX.high[k] + 0.01):
            command = np.zeros(3)
            command[k] = value
            message = _refusal(command)
            assert f"{axis} {value:g}" in message and "outside" in message, message
            others = [a for a in AXES if a != axis]
            assert not any(f"{a} " in message.split(": ", 1)[1] for a in others), message


def test_limit_keeps_a_trained_command_and_scales_a_corner_onto_the_ellipsoid() -> None:
    """The box's corners are outside the ellipsoid the engine was trained on: limit() scales them
    toward standing along the same direction, onto the ellipsoid; inside, nothing changes."""
    inside = np.array([0.1, 0.05, 0.2])
    assert BOX.ellipsoid(inside) < 1.0
    assert np.array_equal(BOX.limit(inside), inside)
    corner = np.array([0.3, 0.15, 1.0])
    assert BOX.ellipsoid(corner) > 1.0
    limited = BOX.limit(corner)
    assert BOX.ellipsoid(limited) == pytest.approx(1.0, abs=1e-9)
    scale = limited / corner
    assert 0.0 < scale[0] < 1.0 and np.allclose(scale, scale[0], rtol=0, atol=1e-12)  # same direction, shorter
    backward = np.array([-0.1, -0.15, -1.0])
    assert BOX.ellipsoid(BOX.limit(backward)) == pytest.approx(1.0, abs=1e-9)


def test_normalised_maps_minus_one_to_one_onto_the_box_ends() -> None:
    """moveToward's units: +1 the box's high end, -1 its low end, 0 standing."""
    assert BOX.normalised([1.0, -1.0, 0.0]).tolist() == [BOX.high[0], BOX.low[1], 0.0]
    assert BOX.normalised([-1.0, 0.5, -0.5]).tolist() == pytest.approx([BOX.low[0], 0.5 * BOX.high[1], 0.5 * BOX.low[2]])


# --- schedules -------------------------------------------------------------------------------------

def test_a_schedule_is_a_function_of_its_seed_and_stays_in_the_ellipsoid() -> None:
    """Evolution draws a generation's schedule from its seed: the same seed, the same schedule."""
    first = BOX.schedule(60.0, np.random.default_rng(7))
    assert first == BOX.schedule(60.0, np.random.default_rng(7))
    assert first != BOX.schedule(60.0, np.random.default_rng(8))
    starts = np.array([s[0] for s in first])
    assert starts[0] == 0.0 and starts[-1] < 60.0
    gaps = np.diff(starts)
    assert (gaps >= BOX.segment_s[0] - 1e-5).all() and (gaps <= BOX.segment_s[1] + 1e-5).all()
    for segment in first:
        command = np.array(segment[1:])
        assert not command.any() or BOX.ellipsoid(command) <= 1.0 + 1e-5, segment


def test_surface_draws_a_share_of_commands_on_the_ellipsoid_and_zero_keeps_old_schedules() -> None:
    """`[command] surface`: that share of the non-stop draws lies on the inscribed ellipsoid (where
    uniform draws rarely go); at 0 no extra number is drawn, so earlier runs' schedules stay the same."""
    import dataclasses

    edgy = dataclasses.replace(BOX, surface=0.5, idle=0.0)
    rng = np.random.default_rng(3)
    radii = np.array([edgy.ellipsoid(edgy.draw(rng)) for _ in range(2000)])
    assert 0.45 < np.isclose(radii, 1.0, atol=1e-9).mean() < 0.55 and (radii <= 1.0 + 1e-9).all()
    plain, rng = dataclasses.replace(BOX, surface=0.0, idle=0.0), np.random.default_rng(4)
    drawn = np.array([plain.draw(rng) for _ in range(50)])
    rng = np.random.default_rng(4)  # the draw as it was before `surface`: idle, direction, radius
    before = []
    for _ in range(50):
        rng.random()
        direction = rng.normal(size=3)
        before.append(plain.centre + plain.semi * (direction / np.linalg.norm(direction) * rng.random() ** (1 / 3)))
    assert np.array_equal(drawn, np.array(before))
    assert (np.abs(np.array([plain.ellipsoid(c) for c in drawn]) - 1.0) > 1e-6).all()


def test_the_uniform_benchmark_gait_is_the_walk_gait_without_its_edge_draws() -> None:
    """benchmarks/walk-uniform.toml (docs/results.md's uniformly trained seeds) is the nominal floor's
    walk gait with `surface = 0` and nothing else changed, so its figures speak of that engine."""
    variant = (ROOT / "benchmarks" / "walk-uniform.toml").read_text().splitlines()
    assert len(variant) == len(NOMINAL)
    assert [a for a, b in zip(variant, NOMINAL) if a != b] == [v for v in variant if v.startswith("surface = 0.0 ")]
    box = load_gait(str(ROOT / "benchmarks" / "walk-uniform.toml")).command
    assert box.surface == 0.0 and BOX.surface == 0.3


def test_the_wide_benchmark_gait_is_the_walk_gait_with_four_ranges_widened() -> None:
    """benchmarks/walk-wide.toml (docs/results.md) changes only the ranges its champions pressed against."""
    variant = (ROOT / "benchmarks" / "walk-wide.toml").read_text().splitlines()[3:]  # after its 3-line header
    assert len(variant) == len(NOMINAL)
    changed = [a.split("=")[0].strip() for a, b in zip(NOMINAL, variant) if a != b]
    assert changed == ["left_hip_pitch", "left_hip_pitch.offset.vx", "left_hip_yaw.cos.yaw", "gain"]
    wide = load_gait(str(ROOT / "benchmarks" / "walk-wide.toml"))
    assert wide.offset_ranges["left_hip_pitch"] == (-0.30, 0.30) and wide.reflexes[1].gain_range == (-0.30, 0.30)


def test_score_after_s_reaches_the_task_and_moves_where_each_segment_is_scored(tmp_path) -> None:
    """`[command] score_after_s` (default 1.0): read from the gait file into the Task; a walk's
    tracking fitness changes when the start of each segment is scored too; a negative one is refused."""
    from gaitgen.drive.velocity import read_velocities, run_schedules
    from gaitgen.sim.task import Task
    from gaitgen.sim.tracking import tracking_fitness

    text = (ROOT / "src" / "gaitgen" / "gaits" / "walk.toml").read_text()
    quick = tmp_path / "quick.toml"
    quick.write_text(text.replace("idle = 0.1 ", "score_after_s = 0.25\nidle = 0.1 "))
    result = read_result(ENGINE)
    assert Task.for_gait(result.robot, result.gait).score_after_s == 1.0
    assert Task.for_gait(result.robot, load_gait(str(quick), result.robot)).score_after_s == 0.25
    schedule = read_velocities("0:0.2,0,0 3:0,0,0.6")
    traj = run_schedules(result, [schedule], 6.0)
    plan = tuple((segment.at, *segment.command) for segment in schedule)
    late, early = (tracking_fitness(traj, plan, BOX.sigma, np.ones(1), after) for after in (1.0, 0.25))
    assert late[0] != early[0] and np.isfinite(early[0])
    quick.write_text(text.replace("idle = 0.1 ", "score_after_s = -1\nidle = 0.1 "))
    with pytest.raises(UsageError) as refused:
        load_gait(str(quick), result.robot)
    assert "score_after_s" in str(refused.value) and len(str(refused.value).splitlines()) == 1


def test_the_settle_benchmark_gait_is_the_walk_gait_scoring_from_half_a_second() -> None:
    variant = (ROOT / "benchmarks" / "walk-settle.toml").read_text().splitlines()[2:]  # after its 2-line header
    assert [v for v in variant if not v.startswith("score_after_s")] == NOMINAL
    assert load_gait(str(ROOT / "benchmarks" / "walk-settle.toml")).command.score_after_s == 0.5


@pytest.mark.parametrize(("name", "header", "pushes", "bumps", "field"),
                         [("walk-worlds", 3, (0.0, 2.0), (0.0, 0.015), "strip"),
                          ("walk-worlds-hard", 2, (1.0, 3.0), (0.005, 0.02), "strip"),
                          ("walk-worlds-around", 2, (1.0, 3.0), (0.005, 0.02), "around")])
def test_the_worlds_benchmark_gaits_are_the_walk_gait_in_two_worlds(name, header, pushes, bumps, field) -> None:
    """benchmarks/walk-worlds*.toml (docs/results.md): the nominal floor's walk gait, then a [worlds] table."""
    variant = (ROOT / "benchmarks" / f"{name}.toml").read_text().splitlines()[header:]
    assert variant[: len(NOMINAL)] == NOMINAL and "[worlds]" in variant[len(NOMINAL):]
    gait = load_gait(str(ROOT / "benchmarks" / f"{name}.toml"))
    assert gait.worlds == 2 and gait.worlds_worst == 0
    ranges = dict(gait.world_ranges)
    assert tuple(ranges["push_Ns"]) == pushes and tuple(ranges["bump_height_m"]) == bumps
    assert world_ranges(gait, 16.0).bump_field == field


def test_the_lift_benchmark_gait_is_the_hard_worlds_gait_with_a_lift_on_the_knee() -> None:
    variant = (ROOT / "benchmarks" / "walk-lift.toml").read_text().splitlines()[2:]
    hard = (ROOT / "benchmarks" / "walk-worlds-hard.toml").read_text().splitlines()[2:]
    assert [v for v in variant if not v.startswith("left_knee.lift.")] == hard
    gait = load_gait(str(ROOT / "benchmarks" / "walk-lift.toml"))
    assert {(joint, part) for joint, part, _, _ in gait.command.terms if part == "lift"} == {("left_knee", "lift")}


def test_the_shipped_walk_gait_is_the_hard_worlds_gait_with_two_torso_pitch_reflexes() -> None:
    """src/gaitgen/gaits/walk.toml (docs/results.md, "Torso-pitch reflexes"): benchmarks/walk-worlds-hard.toml's
    gait and AngleY to the hip pitch and to the ankle pitch, nothing else changed but the header."""
    hard = load_gait(str(ROOT / "benchmarks" / "walk-worlds-hard.toml"))
    pitch = load_gait("walk")
    assert pitch.reflexes[: len(hard.reflexes)] == hard.reflexes
    added = pitch.reflexes[len(hard.reflexes):]
    assert [(r.signal, r.joints) for r in added] == [("AngleY", ("left_hip_pitch", "right_hip_pitch")),
                                                      ("AngleY", ("left_ankle_pitch", "right_ankle_pitch"))]
    assert pitch.world_ranges == hard.world_ranges and pitch.command == hard.command
    shipped = (ROOT / "src" / "gaitgen" / "gaits" / "walk.toml").read_text().splitlines()
    base = (ROOT / "benchmarks" / "walk-worlds-hard.toml").read_text().splitlines()
    body = next(i for i, line in enumerate(base) if not line.startswith("#"))
    assert [line for line in base[body:] if line not in shipped] == []


def test_the_around_lift_benchmark_gait_is_the_disc_s_gait_with_the_knee_s_and_the_ankle_s_lift() -> None:
    variant = (ROOT / "benchmarks" / "walk-around-lift.toml").read_text().splitlines()[3:]
    around = (ROOT / "benchmarks" / "walk-worlds-around.toml").read_text().splitlines()[2:]
    assert [v for v in variant if ".lift." not in v] == around
    gait = load_gait(str(ROOT / "benchmarks" / "walk-around-lift.toml"))
    lifted = {joint for joint, part, _, _ in gait.command.terms if part == "lift"}
    assert lifted == {"left_knee", "left_ankle_pitch"} and world_ranges(gait, 16.0).bump_field == "around"


def test_a_lift_bends_the_knee_in_one_half_of_its_leg_s_step_and_its_followers_keep_the_foot_parallel() -> None:
    """`lift` (a half wave of the leg's clock, following as offsets do): knee + L max(x, 0), hip and
    ankle pitch - L/2 max(x, 0) on the leg whose clock is positive, nothing in the other half, and
    no lift the same targets as a CPG without the term."""
    joints = 3  # knee, hip pitch, ankle pitch of one leg; both follow the knee at -0.5
    follows = np.zeros((joints, joints))
    follows[1, 0] = follows[2, 0] = -0.5
    rng = np.random.default_rng(3)
    parts = [rng.uniform(-0.2, 0.2, (1, joints, len(FEATURES))) for _ in range(3)]
    tau = np.zeros((1, len(FEATURES)))
    tau[0, 0] = 0.06
    lift = np.zeros((1, joints, len(FEATURES)))
    lift[0, 0, 0] = 0.3  # the knee's base lift
    leg = np.zeros(joints, dtype=int)
    plain = CommandedCPG(tau, *parts, leg, leg == 1, follows)
    lifted = CommandedCPG(tau, *parts, leg, leg == 1, follows, lift=lift)
    unlifted = CommandedCPG(tau, *parts, leg, leg == 1, follows, lift=np.zeros_like(lift))
    seen = []
    for _ in range(60):
        x = plain.state()[0][0, 0]
        extra = lifted.targets()[0] - plain.targets()[0]
        assert extra == pytest.approx(0.3 * max(x, 0.0) * np.array([1.0, -0.5, -0.5]), abs=1e-12)
        assert np.array_equal(unlifted.targets(), plain.targets())
        seen.append(x)
        for cpg in (plain, lifted, unlifted):
            cpg.step(0.01)
    assert min(seen) < -0.5 and max(seen) > 0.5  # both halves of the step were seen


def test_validation_schedules_are_prefixes_of_each_other() -> None:
    """Every validation, champion check and replay sees one schedule, whatever the episode's length."""
    short, long = BOX.validation(30.0), BOX.validation(120.0)
    assert len(long) > len(short) >= 2
    assert long[: len(short)] == short
    assert BOX.validation(30.0) == short


def test_command_at_picks_the_segment_holding_at_each_time() -> None:
    schedule = ((0.0, 0.1, 0.0, 0.0), (2.0, 0.0, 0.1, 0.0), (5.0, 0.0, 0.0, 0.5))
    times = np.array([0.0, 1.999, 2.0, 4.99, 5.0, 100.0])
    expected = [[0.1, 0, 0], [0.1, 0, 0], [0, 0.1, 0], [0, 0.1, 0], [0, 0, 0.5], [0, 0, 0.5]]
    assert command_at(schedule, times).tolist() == expected


# --- the engine, tick by tick, without physics ------------------------------------------------------

ABRUPT = [(0.3, 0.0, 0.0), (-0.1, 0.15, -1.0), (0.0, 0.0, 1.0), (0.0, 0.0, 0.0)]


def _asked(plan: dict[int, tuple], ticks: int, accel: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """What the engine asked the shaper for (before its clip and slew) each tick, the stand pose
    first, and the command its CPG followed each tick."""
    engine, _ = engine_of(read_result(ENGINE), 1, 10.0)
    if accel is not None:
        engine._accel = np.full(3, accel)  # the slew bypassed: a new command is followed at once
    readings = np.zeros((1, len(engine.keys))) if engine.keys else None
    asked, followed = [engine.shaper.wanted[0].copy()], []
    for tick in range(ticks):
        if tick in plan:
            engine.command(plan[tick])
        engine(tick, readings)
        asked.append(engine.shaper.wanted[0].copy())
        followed.append(engine.current[0].copy())
    return np.array(asked), np.array(followed)


def test_abrupt_commands_keep_every_asked_joint_target_continuous() -> None:
    """Commands jumping across the box every second: the joint targets the engine asks for step no
    more per tick than the servos can move, or than the engine's own steady gait at one of those
    commands already does (the shaper slews those; 15 % spare), and each command is reached within
    its second. Without the command slew the same requests jump far past that bound."""
    result = read_result(ENGINE)
    robot = result.robot
    max_step = robot.max_speed * robot.biped.physics.control_period
    own = np.zeros(robot.model.nu)
    for command in ABRUPT:  # each command held: the gait's own fastest step per motor, once faded in
        steady, _ = _asked({0: command}, 400)
        own = np.maximum(own, np.abs(np.diff(steady[200:], axis=0)).max(axis=0))
    bound = np.maximum(max_step, own)
    plan = {t: ABRUPT[(t // 100) % len(ABRUPT)] for t in range(0, 700, 100)}
    asked, followed = _asked(plan, 700)
    steps = np.abs(np.diff(asked, axis=0))
    assert (steps <= 1.15 * bound + 1e-12).all(), (steps / bound).max(axis=0)
    for tick, command in plan.items():  # the CPG follows each command (on the ellipsoid) by the next
        assert followed[tick + 99] == pytest.approx(BOX.limit(command), abs=1e-9), (tick, command)
    bypassed, _ = _asked(plan, 700, accel=1e6)
    assert (np.abs(np.diff(bypassed, axis=0)) / bound).max() > 2.0  # the test can fail


@pytest.mark.parametrize("how", ["command", "stop"])
def test_a_stop_fades_the_stepping_out_to_the_stand_pose(how) -> None:
    """(0, 0, 0) or stop() after 2 s of walking: still stepping half a second later (a fade, not a
    halt), standing still in exactly the stand pose by 2 s."""
    result = read_result(ENGINE)
    robot = result.robot
    engine, _ = engine_of(result, 1, 10.0)
    readings = np.zeros((1, len(engine.keys))) if engine.keys else None
    engine.command((0.2, 0.0, 0.3))
    sent = [engine(tick, readings)[0].copy() for tick in range(200)]
    assert engine.walking[0] and np.abs(np.array(sent[100:]) - robot.stand_ctrl).max() > 0.05  # it stepped
    if how == "command":
        engine.command((0.0, 0.0, 0.0))
    else:
        assert engine.stop() == pytest.approx(1.0)
    for tick in range(200, 250):
        engine(tick, readings)
    assert engine.walking[0]  # fading out
    for tick in range(250, 400):
        last = engine(tick, readings)[0]
    assert not engine.walking[0]
    assert np.abs(last - robot.stand_ctrl).max() <= 1e-6
    assert np.abs(engine.current[0]).max() == 0.0


# --- the tracking fitness on a made-up torso ----------------------------------------------------------

def _torsos(robot, velocities: list[float], seconds: float = 6.0):
    """Trajectories whose rows move straight along x at these speeds (m/s), heading 0, at stand height."""
    from gaitgen.sim.trajectories import Trajectories

    steps = round(seconds / robot.model.opt.timestep)
    traj = Trajectories.empty(robot, len(velocities), steps, 0, keep_qpos=False)
    t = np.arange(1, steps + 1) * traj.timestep
    for row, v in enumerate(velocities):
        traj.torso[row, :, 0] = traj.start[0] + v * t
        traj.torso[row, :, 1] = traj.start[1]
        traj.torso[row, :, 2] = traj.start[2]
        traj.torso[row, :, 3:7] = (1.0, 0.0, 0.0, 0.0)
    return traj


def test_tracking_fitness_scores_following_the_command_standing_zero_and_backward_below(robot) -> None:
    """Following (0.2, 0, 0) exactly scores 1 - exp(-sum((c / sigma)^2)) (what standing would have
    scored is subtracted), standing 0, walking the wrong way less than 0; a fall scores its segment 0."""
    from gaitgen.sim.tracking import tracking_fitness

    traj = _torsos(robot, [0.2, 0.0, -0.2, 0.2])
    traj.fall_step[3] = 200  # fell at 1 s, before the scored window ends
    schedule = ((0.0, 0.2, 0.0, 0.0),)
    sigma = np.asarray(BOX.sigma)
    fitness = tracking_fitness(traj, schedule, BOX.sigma, np.ones(4))
    still = math.exp(-float(((np.array([0.2, 0.0, 0.0]) / sigma) ** 2).sum()))
    assert fitness[0] == pytest.approx(1.0 - still, abs=1e-6)
    assert fitness[1] == pytest.approx(0.0, abs=1e-9)
    assert fitness[2] < -0.01
    assert fitness[3] == 0.0
    half = tracking_fitness(traj, schedule, BOX.sigma, np.full(4, 0.5))
    assert half[0] == pytest.approx(0.5 * fitness[0])  # times the share of the episode it stood
    stop_only = tracking_fitness(traj, ((0.0, 0.0, 0.0, 0.0),), BOX.sigma, np.ones(4))
    assert stop_only.tolist() == [0.0] * 4  # a stop request is no measure of the genes


# --- gaitgen drive on the walk engine -----------------------------------------------------------------

def test_random_joystick_schedules_are_walked_without_a_fall() -> None:
    """The standard test of a command-conditioned walk: a new random command every 2-4 s."""
    out = drive_json("--random", "2", "--seconds", "12")
    assert {"schedules", "falls", "rms_vx", "rms_vy", "rms_yaw", "segments"} <= set(out)
    assert out["schedules"] == 2 and {row["schedule"] for row in out["segments"]} == {0, 1}
    assert out["falls"] == 0, out["segments"]
    assert out["rms_vx"] < 0.1 and out["rms_yaw"] < 0.5, out


def test_goto_walks_to_the_goal_and_stops() -> None:
    out = drive_json("--goto", "1,0,0")
    assert out["fell"] is False and out["seconds"] is not None, out  # it arrived
    assert out["error_m"] < 0.10 and out["error_rad"] < 0.10, out


def test_a_velocity_schedule_is_walked_at_its_speeds_and_the_stop_stands() -> None:
    out = drive_json("0:0.2,0,0 6:0,0,0", "--seconds", "12")
    assert out["fell"] is False and out["falls"] == 0
    walk, stop = out["segments"]
    assert walk["command"] == [0.2, 0.0, 0.0] and walk["t0"] == 0.0
    assert walk["vx"] == pytest.approx(0.2, abs=0.05) and abs(walk["yaw_rate"]) < 0.2, walk
    assert abs(stop["vx"]) < 0.02 and abs(stop["yaw_rate"]) < 0.05, stop


def test_a_turn_command_turns_at_about_its_rate_either_way() -> None:
    """Walking forward while turning left, then right: the yaw rate follows the command's sign and size."""
    out = drive_json("0:0.15,0,0.5 6:0.15,0,-0.5 12:0,0,0", "--seconds", "15")
    assert out["fell"] is False
    left, right, _ = out["segments"]
    for segment, sign in ((left, 1.0), (right, -1.0)):
        assert sign * segment["yaw_rate"] == pytest.approx(0.5, abs=0.25), segment
        assert segment["vx"] == pytest.approx(0.15, abs=0.1), segment


@pytest.mark.parametrize("args, needle", [
    (["0:0.5,0,0", "--engine", ENGINE], "vx 0.5 m/s is outside the engine's box"),
    (["0:0.2,0", "--engine", ENGINE], "'0:0.2,0' is not TIME:VX,VY,YAW"),
    (["0:0.2,0,0", "--random", "2"], "give one of SCHEDULE, --random N or --goto"),
    (["--random", "1", "--engine", "frontal"], "not a walk engine"),
    (["0:0.2,0,0", "--engine", "frontal"], "not a walk engine"),
    (["--goto", "1,2", "--engine", ENGINE], "must be X,Y,THETA"),
])
def test_bad_input_is_refused_in_one_line_and_nothing_runs(args, needle) -> None:
    done = run("drive", *args, "--json", timeout=60)
    assert done.returncode == 2 and done.stdout == "", (done.stdout, done.stderr)
    err = done.stderr.strip()
    assert len(err.splitlines()) == 1 and err.startswith("error: ") and needle in err, err


def test_a_walk_engine_gait_that_asks_for_a_soft_stop_check_is_refused(tmp_path) -> None:
    text = (Path(__file__).resolve().parents[1] / "src" / "gaitgen" / "gaits" / "walk.toml").read_text()
    gait = tmp_path / "walk-stop.toml"
    assert "[fitness]" not in text
    gait.write_text(text + "\n[fitness]\nmust_stop = true\n")
    done = run("evolve", str(gait), "--generations", "1", "--out", str(tmp_path / "run"), timeout=60)
    assert done.returncode == 2 and "must_stop: a walk engine stops on its (0, 0, 0) command" in done.stderr
    assert not (tmp_path / "run").exists()


def test_the_goal_planner_keeps_its_near_approach_once_inside_it() -> None:
    """A goal beside the robot: from afar the planner turns toward its bearing; once it has been near,
    it side-steps without turning (the goal's heading), until pushed out past NEAR_M + BLEND_M."""
    from gaitgen.drive.velocity import GoalPlanner

    engine, _ = engine_of(read_result(ENGINE), 1, 1.0)
    planner = GoalPlanner(engine, (0.0, 0.0, 0.0))
    beside = np.array([0.0, -(planner.NEAR_M + 0.2), 0.0])  # to the right, in the blend
    assert planner.wanted(beside)[2] < -0.1  # not yet near: it turns toward the goal's bearing
    assert planner.wanted(np.array([0.0, -(planner.NEAR_M - 0.05), 0.0]))[1] < 0  # near: side-steps right
    drifted = planner.wanted(beside)
    assert drifted[2] == 0.0 and drifted[1] < 0, drifted  # drifted back out: still side-steps, no turn
    far = np.array([0.0, -(planner.NEAR_M + planner.BLEND_M + 0.05), 0.0])
    assert planner.wanted(far)[2] < -0.1  # pushed far out: facing the goal again
