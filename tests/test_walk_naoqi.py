"""The walk engine over NAOqi end to end: ALMotion's move calls in naoqi-sim, and `gaitgen walk-service`
serving GaitgenWalk on a robot. Real subprocesses on free ports, real qi sessions, no mocks."""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

qi = pytest.importorskip("qi")
import test_naoqi as naoqi_tests  # noqa: E402  (its naoqi-sim process helper)
qi.logging.setLevel(qi.logging.SILENT)  # before the first Session: no "[W] qi.path.sdklayout" line

ENGINE = "walk"  # the walk-engine result every test drives (a shipped name or a path)

ROOT = Path(__file__).resolve().parents[1]
ENV = dict(os.environ, QI_LOG_LEVEL="silent")
GOAL = (1.0, 0.5, 1.57)  # m, m, rad in the robot's frame when moveTo is called
NEAR_M, NEAR_RAD = 0.15, 0.15
MOVE_TIMEOUT_S = 100.0  # about 12 s of walking idle; a loaded host slows the real-time sim and its clients
SERVICE_S = 150  # the walk service's --seconds: past every moveTo the tests make, and its stand-up


def free_port() -> int:
    with socket.socket() as so:
        so.bind(("127.0.0.1", 0))
        return so.getsockname()[1]


def gaitgen(*args: str) -> list[str]:
    return [sys.executable, "-m", "gaitgen.cli", *args]


def ready_line(proc: subprocess.Popen, stream, timeout: float = 60.0) -> str:
    """The READY line a gaitgen server prints once it serves (with --json: on stderr); read on a
    thread that stops there, so a server that never gets ready fails the test instead of hanging it."""
    seen: list[str] = []

    def read() -> None:
        for line in iter(stream.readline, ""):
            seen.append(line)
            if line.startswith("READY"):
                return

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    reader.join(timeout)
    if not (seen and seen[-1].startswith("READY")):
        raise RuntimeError(f"{proc.args[3]} printed no READY line in {timeout:g} s: " + "".join(seen))
    return seen[-1]


class NaoqiSim(naoqi_tests.NaoqiSim):
    """tests/test_naoqi.py's naoqi-sim process and session, with a walk engine (or --engine none)."""

    def __init__(self, engine: str) -> None:
        super().__init__("--engine", engine)


@pytest.fixture
def fresh():
    """A naoqi-sim of its own with the walk engine: a robot standing at the origin."""
    nao = NaoqiSim(ENGINE)
    try:
        yield nao
    finally:
        nao.kill()


def relative(before, after) -> tuple[float, float, float]:
    """`after` (x, y, theta) in the frame of `before`: forward m, left m, turned rad (wrapped)."""
    c, s = math.cos(before[2]), math.sin(before[2])
    dx, dy = after[0] - before[0], after[1] - before[1]
    return c * dx + s * dy, -s * dx + c * dy, math.remainder(after[2] - before[2], 2 * math.pi)


def move_to(walker, motion, goal=GOAL) -> tuple[tuple[float, float, float], str | None]:
    """moveTo(goal), blocking for the client (with a deadline here): where the robot went, in its own
    frame before the call (ALMotion's odometry), and the call's error (None: it returned)."""
    before = motion.getRobotPosition(True)
    future = walker.moveTo(*goal, _async=True)
    future.wait(int(MOVE_TIMEOUT_S * 1000))
    assert future.isFinished(), f"moveTo{goal} did not return within {MOVE_TIMEOUT_S:g} s"
    return relative(before, motion.getRobotPosition(True)), (future.error() if future.hasError() else None)


def assert_near(went, goal=GOAL) -> None:
    x, y, theta = went
    miss = math.hypot(x - goal[0], y - goal[1])
    turn = abs(math.remainder(theta - goal[2], 2 * math.pi))
    assert miss < NEAR_M and turn < NEAR_RAD, f"ended at {went}, {miss:.3f} m and {turn:.3f} rad from {goal}"


def assert_bad_commands_refused(walker, motion) -> None:
    """Not numbers, not finite, outside the box, moveToward past -1..1: a RuntimeError with one clear
    line each, and nothing moves."""
    angles = motion.getAngles("Body", False)
    bad = [
        (lambda: walker.move(float("nan"), 0.0, 0.0), "ALMotion::move: x, y and theta must be finite"),
        (lambda: walker.move(0.5, 0.0, 0.0), "vx 0.5 m/s is outside the engine's box"),
        (lambda: walker.move("a", 0.0, 0.0), "ALMotion::move: x, y and theta must be numbers"),
        (lambda: walker.moveToward(2.0, 0.0, 0.0), "ALMotion::moveToward: each of x, y, theta must be within -1..1"),
        (lambda: walker.moveTo(float("inf"), 0.0, 0.0), "ALMotion::moveTo: x, y and theta must be finite"),
    ]
    for call, message in bad:
        with pytest.raises(RuntimeError) as refused:
            call()
        assert message in str(refused.value) and len(str(refused.value).splitlines()) == 1, str(refused.value)
    time.sleep(0.3)  # 30 ticks: a motion the calls started would show by now
    assert walker.moveIsActive() is False
    assert walker.getRobotVelocity() == [0.0, 0.0, 0.0]
    assert motion.getAngles("Body", False) == angles


def test_move_to_walks_to_the_pose_and_returns_standing(fresh) -> None:
    """A plain NAOqi client: wakeUp, then the blocking moveTo; it returns once arrived and stopped."""
    nao = fresh
    nao.motion.wakeUp()
    went, error = move_to(nao.motion, nao.motion)
    assert error is None and nao.motion.robotIsFallen() is False, error
    assert_near(went)
    assert nao.motion.moveIsActive() is False  # moveTo returns once the stepping has faded out
    assert not nao.stop()["fell"]


def test_bad_move_commands_are_refused_and_nothing_moves(fresh) -> None:
    nao = fresh
    nao.motion.wakeUp()
    assert_bad_commands_refused(nao.motion, nao.motion)
    assert not nao.stop()["fell"]


def test_move_walks_forward_until_stop_move(fresh) -> None:
    """move(0.2, 0, 0) is followed (the engine's slewed command reaches it exactly), walks forward,
    ignores a bad call in between, and stopMove ends the stepping within 2 s."""
    nao = fresh
    motion = nao.motion
    motion.wakeUp()
    before = motion.getRobotPosition(True)
    motion.move(0.2, 0.0, 0.0)
    time.sleep(1.0)
    assert motion.moveIsActive() is True
    assert motion.getRobotVelocity() == pytest.approx([0.2, 0.0, 0.0], abs=1e-6)
    with pytest.raises(RuntimeError, match="outside the engine's box"):
        motion.move(0.0, 0.5, 0.0)
    assert motion.getRobotVelocity() == pytest.approx([0.2, 0.0, 0.0], abs=1e-6)  # the refusal changed nothing
    time.sleep(2.0)
    motion.stopMove()
    deadline = time.time() + 2.0
    while motion.moveIsActive() and time.time() < deadline:
        time.sleep(0.05)
    assert motion.moveIsActive() is False
    forward, left, _ = relative(before, motion.getRobotPosition(True))
    assert motion.robotIsFallen() is False
    assert forward > 0.3 and abs(left) < 0.5 * forward, (forward, left)
    assert not nao.stop()["fell"]


def start_walk_service(url: str, seconds: int = SERVICE_S) -> subprocess.Popen:
    """`gaitgen walk-service` on the robot at `url`, once it has registered GaitgenWalk."""
    service = subprocess.Popen(gaitgen("walk-service", "--url", url, "--engine", ENGINE, "--seconds", str(seconds), "--json"),
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV, cwd=ROOT)
    try:
        assert ready_line(service, service.stderr).split()[1] == "GaitgenWalk"  # --json: READY on stderr
    except BaseException:
        service.kill()
        service.wait()
        raise
    return service


def _output(service: subprocess.Popen) -> str:
    """What a walk service that has ended printed (for an assertion's message)."""
    try:
        out, err = service.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        return "(still running)"
    return f"exit {service.returncode}: {out} {err}"


def test_walk_service_serves_gaitgen_walk_on_a_robot() -> None:
    """naoqi-sim without an engine (its ALMotion refuses move) and `gaitgen walk-service` on it: a plain
    client walks the robot with GaitgenWalk's moveTo, bad commands are refused, and SIGINT ends
    the service with the soft stop, failing a moveTo still under way, and its summary."""
    nao = NaoqiSim("none")
    service = None
    try:
        nao.motion.wakeUp()
        with pytest.raises(RuntimeError, match="no walk engine"):
            nao.motion.move(0.1, 0.0, 0.0)
        service = start_walk_service(nao.url)
        client = qi.Session()
        client.connect(nao.url)
        walk = client.service("GaitgenWalk")
        went, error = move_to(walk, nao.motion)
        if error is not None or nao.motion.robotIsFallen():
            service.send_signal(signal.SIGINT)  # its soft stop and its summary, then naoqi-sim's
            ended = _output(service)
            pytest.fail(f"moveTo: {error}, went {went}; service: {ended}; naoqi-sim: {nao.stop()}")
        assert_near(went)
        assert walk.moveIsActive() is False
        time.sleep(0.5)  # the shaper's last slew to the stand pose
        assert_bad_commands_refused(walk, nao.motion)
        pending = walk.moveTo(0.5, 0.0, 0.0, _async=True)
        time.sleep(1.5)
        assert walk.moveIsActive() is True and not pending.isFinished()
        service.send_signal(signal.SIGINT)
        out, err = service.communicate(timeout=30)
        assert pending.wait(10000) and pending.hasError()
        assert "stopped (the walk service is ending)" in pending.error(), pending.error()
        summary = json.loads(out)
        assert summary["stopped_by"] == "signal" and summary["fell"] is False, summary
        assert summary["service"] == "GaitgenWalk" and summary["seconds"] < SERVICE_S
        assert service.returncode == 0, (service.returncode, err)  # a service ends by a signal: its normal end, as naoqi-sim's
        with pytest.raises(RuntimeError):
            client.service("GaitgenWalk")  # gone with its process
        client.close()
        assert nao.motion.getStiffnesses("Body") == [0.0] * 22  # the service rested the robot at its end
        assert not nao.stop()["fell"]
    finally:
        if service is not None and service.poll() is None:
            service.kill()
            service.wait()
        nao.kill()


def test_a_fall_during_a_walk_service_move_to_fails_it_with_the_fall() -> None:
    """Limp under a walk-service moveTo, the robot falls: the service rests it and exits 1, and the
    client's moveTo fails saying the robot fell (not a dropped connection)."""
    nao = NaoqiSim("none")
    service = None
    try:
        nao.motion.wakeUp()
        service = start_walk_service(nao.url)
        client = qi.Session()
        client.connect(nao.url)
        walk = client.service("GaitgenWalk")
        start = nao.motion.getRobotPosition(True)
        pending = walk.moveTo(2.0, 0.0, 0.0, _async=True)
        deadline = time.time() + 30
        while relative(start, nao.motion.getRobotPosition(True))[0] < 0.1 and time.time() < deadline:
            time.sleep(0.1)  # walking, past the service's stand-up
        nao.motion.setStiffnesses("Body", 0.0)  # a push it cannot take: limp, it falls
        out, err = service.communicate(timeout=30)
        assert service.returncode == 1, (out, err)
        summary = json.loads(out)
        assert summary["fell"] is True and summary["stopped_by"] == "fall", summary
        assert len(err.strip().splitlines()) == 1 and "fell" in err, err
        assert pending.wait(10000) and pending.hasError()
        assert "ALMotion::moveTo: the robot fell" in pending.error(), pending.error()
        client.close()
    finally:
        if service is not None and service.poll() is None:
            service.kill()
            service.wait()
        nao.kill()


def test_the_docs_walk_example_walks_to_its_pose(fresh) -> None:
    """docs/qi_walk_example.py, a plain qi script, against naoqi-sim's ALMotion: it prints the error."""
    done = subprocess.run([sys.executable, str(ROOT / "docs" / "qi_walk_example.py"), fresh.url, "ALMotion"],
                          capture_output=True, text=True, env=ENV, timeout=120)
    assert done.returncode == 0, done.stderr
    words = done.stdout.split()
    error_m, error_rad = float(words[words.index("cm") - 1]) / 100, float(words[words.index("rad") - 1])
    assert error_m < NEAR_M and error_rad < NEAR_RAD and "fallen: False" in done.stdout, done.stdout
    assert not fresh.stop()["fell"]
