"""gaitgen drive: one CPG steered between the shipped gaits; continuity, refusals, a walk and a stop.

The shipped results are regenerated from time to time, so these check behaviour (thresholds), not
numbers.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from gaitgen.cli import main
from gaitgen.control import steer
from gaitgen.cpg import amplitude, mean_period, trajectory
from gaitgen.drive.run import blocks, union
from gaitgen.drive.schedule import Segment, drive_commands, read_schedule
from gaitgen.robots import DEFAULT_ROBOT, load

ROBOT = load(DEFAULT_ROBOT)
DT = ROBOT.biped.physics.control_period


def _raw_targets(plan: dict[int, str], ticks: int) -> tuple[steer.Driver, np.ndarray]:
    driver = steer.Driver(ROBOT, blocks(union(drive_commands(), set())))
    raw = []
    for tick in range(ticks):
        if tick in plan:
            driver.command(plan[tick])
        raw.append(driver.targets())
        driver.step()
    return driver, np.array(raw)


def _own_steps(driver: steer.Driver) -> np.ndarray:
    """Per union joint, the largest step between ticks of the shipped gaits' own CPGs (some exceed
    the joint's max speed: the shaper slews them, in a replay as here)."""
    own = np.zeros(len(driver.joints))
    for result in drive_commands().values():
        steps = np.abs(np.diff(trajectory(result.cpg(), 600, DT)[0], axis=0)).max(axis=0)
        for joint, step in zip(map(ROBOT.biped.resolve, result.gait.joints), steps):  # gait files name joints by role
            own[driver.joints.index(joint)] = max(own[driver.joints.index(joint)], step)
    return own


PLAN = {0: "forward", 500: "left", 1100: "stop", 1500: "forward"}


def test_a_switch_keeps_every_raw_cpg_target_continuous(monkeypatch) -> None:
    """forward -> left -> stop -> forward: the Driver's raw target (before the shaper's clip and slew)
    never steps more than the joint's max speed x 10 ms or, where the gait itself runs faster than
    that, than the gait does (10 % spare); an instant morph breaks that bound many times over."""
    driver, raw = _raw_targets(PLAN, 2000)
    bound = np.maximum(ROBOT.max_speed[driver.joint_ids] * DT, _own_steps(driver))
    steps = np.abs(np.diff(raw, axis=0))
    assert (steps <= 1.1 * bound).all(), (steps / bound).max(axis=0)
    for tick, name in PLAN.items():  # every switch moved something
        assert np.abs(raw[tick + 300] - raw[tick]).max() > 0.05, name
    monkeypatch.setattr(steer, "MORPH_S", 0.01)
    monkeypatch.setattr(steer, "STOP_S", 0.01)
    _, instant = _raw_targets(PLAN, 2000)
    assert (np.abs(np.diff(instant, axis=0)) / bound).max() > 3.0


def test_a_gait_runs_on_its_own_limit_cycle_and_the_driver_sends_what_the_robot_takes() -> None:
    """After the fade-in the union's oscillators of a command swing as its result's own CPG does;
    every servo command vector is in range and within a tick's max-speed step of the last."""
    driver = steer.Driver(ROBOT, blocks(union(drive_commands(), set())))
    assert np.array_equal(driver.step(), ROBOT.stand_ctrl)  # stopped at the start: the stand pose
    driver.command("left")
    raw, sent = [], []
    for _ in range(1500):
        raw.append(driver.targets())
        sent.append(driver.step())
    sent = np.array(sent)
    assert sent.shape == (1500, ROBOT.model.nu)
    assert ((sent >= ROBOT.ctrl_low - 1e-12) & (sent <= ROBOT.ctrl_high + 1e-12)).all()
    assert (np.abs(np.diff(sent, axis=0)) <= ROBOT.max_speed * DT + 1e-12).all()
    result = drive_commands()["left"]
    own = np.array(raw)[-1000:, [driver.joints.index(ROBOT.biped.resolve(j)) for j in result.gait.joints]]
    alone = trajectory(result.cpg(), 1500, DT)[0, -1000:]
    for j in range(own.shape[1]):
        assert amplitude(own[:, j]) == pytest.approx(amplitude(alone[:, j]), rel=0.02)
        assert mean_period(own[:, j], DT) == pytest.approx(mean_period(alone[:, j], DT), rel=0.02)


def _refused(capsys, *argv: str) -> str:
    assert main(list(argv)) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    return err


@pytest.mark.parametrize("schedule, extra, needles", [
    ("0:forward 4:jump", [], ["unknown command 'jump'", "known: forward"]),
    ("0:forward 5:left 3:stop", [], ["times must increase", "stop at 3 s"]),
    ("2:forward", [], ["first segment must start at 0"]),
    ("0:forward -1:stop", [], ["negative"]),
    ("0:forward 4", [], ["'4' is not TIME:COMMAND"]),
    ("0:forward 4:stop@0.1", [], ["stop at 4 s takes no @speed"]),
    ("0:forward 9:stop", ["--seconds", "8"], ["stop at 9 s starts at or after the end", "--seconds 8"]),
    ("0:forward@5", [], ["forward@5: speed outside the shipped range of forward", "m/s"]),
])
def test_bad_schedules_are_refused_in_one_line_and_nothing_is_written(tmp_path: Path, capsys, schedule, extra,
                                                                     needles) -> None:
    plot = tmp_path / "drive.png"
    err = _refused(capsys, "drive", schedule, *extra, "--plot", str(plot))
    for needle in needles:
        assert needle in err, err
    assert not plot.exists()


@pytest.mark.parametrize("text, needle", [
    ("[[segment]]\nat = 0.0\ncommand = 'forward'\nspeed = \n", "not valid TOML"),
    ("[[segment]]\nat = 0.0\ncommand = 'forward'\nspeeed = 0.2\n", "segment[0]: unknown key 'speeed'"),
    ("[[segment]]\nat = 'soon'\ncommand = 'forward'\n", "segment[0].at: must be a number"),
])
def test_bad_schedule_files_are_refused_naming_the_file(tmp_path: Path, capsys, text: str, needle: str) -> None:
    path = tmp_path / "drive.toml"
    path.write_text(text)
    err = _refused(capsys, "drive", str(path))
    assert needle in err and str(path) in err, err
    err = _refused(capsys, "drive", str(tmp_path / "missing.toml"))
    assert "cannot read it" in err


def test_a_schedule_file_is_the_same_schedule_as_its_string(tmp_path: Path) -> None:
    path = tmp_path / "drive.toml"
    path.write_text("[[segment]]\nat = 0\ncommand = 'forward'\nspeed = 0.2\n\n"
                    "[[segment]]\nat = 8.5\ncommand = 'left'\n\n[[segment]]\nat = 14\ncommand = 'stop'\n")
    expected = (Segment(0.0, "forward", 0.2), Segment(8.5, "left"), Segment(14.0, "stop"))
    assert read_schedule(str(path)) == read_schedule("0:forward@0.2 8.5:left 14:stop") == expected


def _drive(capsys, *argv: str) -> dict:
    assert main(["drive", *argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_forward_then_stop_walks_and_then_stands_still(tmp_path: Path, capsys) -> None:
    plot = tmp_path / "drive.png"
    summary = _drive(capsys, "0:forward 4:stop", "--seconds", "12", "--plot", str(plot))
    assert not summary["fell"]
    walk, stop = summary["segments"]
    assert (walk["command"], walk["speed"], walk["t0"], walk["t1"]) == ("forward", None, 0.0, 4.0)
    assert walk["vx"] > 0.1 and abs(walk["vy"]) < 0.5 * walk["vx"]
    assert stop["command"] == "stop" and stop["drift_m"] < 0.02  # over 7-12 s: the stop is done by 6.5 s
    assert abs(stop["vx"]) < 0.01 and abs(stop["yaw_rate"]) < 0.02
    assert plot.stat().st_size > 10_000


def test_forward_at_a_speed_walks_about_that_fast(capsys) -> None:
    """A speed inside the measured range (cached from the refusal test when it ran first)."""
    from gaitgen.drive.run import shipped_speed_maps

    low, high = shipped_speed_maps(ROBOT, ["forward"])["forward"].range
    speed = round(low + 0.4 * (high - low), 3)
    summary = _drive(capsys, f"0:forward@{speed}", "--seconds", "8")
    assert not summary["fell"]
    assert summary["segments"][0]["vx"] == pytest.approx(speed, rel=0.3, abs=0.02)
    assert summary["speed_ranges"]["forward"] == [pytest.approx(low, abs=1e-4), pytest.approx(high, abs=1e-4)]


@pytest.mark.parametrize("command, sign", [("turn-left", 1.0), ("turn-right", -1.0)])
def test_a_turn_after_a_walk_turns_at_about_the_commanded_rate(capsys, command, sign) -> None:
    """After forward, the union's oscillators ran on under the walk's couplings: the turn starts from
    its own phase relations all the same (`Driver._realign`) and turns; unaligned, turn-right fell."""
    summary = _drive(capsys, f"0:forward 4:{command}@0.5 11:stop", "--seconds", "12")
    assert not summary["fell"]
    turn = summary["segments"][1]
    assert turn["speed"] == 0.5 and sign * turn["yaw_rate"] == pytest.approx(0.5, rel=0.35)
    assert summary["speed_units"][command] == "rad/s"


def test_a_closed_loop_result_is_driven_in_a_schedule(capsys) -> None:
    """forward-feedback (the shipped frontal-feedback: reflexes and a contact pull) in a schedule: the
    drive runs in the closed loop, reading the robot's sensors, and walks as its feedback makes it."""
    import dataclasses

    from gaitgen.drive.run import run_driver, schedule_source

    source = schedule_source(ROBOT, read_schedule("0:forward-feedback"), 8.0, {})
    assert source.keys  # it reads sensors
    assert main(["drive", "0:forward-feedback", "--seconds", "8", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert not out["fell"] and out["segments"][0]["vx"] > 0.2, out
    # without its reflexes (the same CPG, open loop) the same schedule walks otherwise
    own = blocks({"forward-feedback": drive_commands()["forward-feedback"]})["forward-feedback"]
    deaf = steer.Driver(ROBOT, {"forward-feedback": dataclasses.replace(own, feedback=None, keys=())})
    heard = steer.Driver(ROBOT, {"forward-feedback": own})
    plan = {0: ("forward-feedback", None)}
    with_reflexes, without = (run_driver(ROBOT, d, plan, 8.0) for d in (heard, deaf))
    assert not deaf.keys and heard.keys
    assert not np.array_equal(np.nan_to_num(with_reflexes.torso), np.nan_to_num(without.torso))


def test_a_speed_on_command_is_the_speed_measured(capsys) -> None:
    """The speed maps are measured on the shipped walks, so a command's @SPEED is what the robot walks:
    within 5 % for the forward walk, 15 % for the turn (its segment starts from the walk's stop)."""
    out = _drive(capsys, "0:forward@0.4 8:turn-left@0.8", "--seconds", "16")
    assert not out["fell"]
    forward, turn = out["segments"]
    assert forward["vx"] == pytest.approx(0.4, rel=0.05) and turn["yaw_rate"] == pytest.approx(0.8, rel=0.15)
