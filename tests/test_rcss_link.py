"""gaitgen.rcss against a real rcssservermj (from .venv-rcss, headless, sync mode): no mocks.

One server for the module; each test joins its own T1 (its own player number) and leaves.
"""

from __future__ import annotations

import itertools
import math
import threading
from pathlib import Path

import pytest

from gaitgen.errors import UsageError
from gaitgen.rcss import (
    RcssLink,
    RcssLost,
    drive,
    free_port,
    load_joint_map,
    place,
    spawn_server,
)
from gaitgen.rcss.sexp import SExpError, format_node, parse

ROOT = Path(__file__).resolve().parents[1]
if not (ROOT / ".venv-rcss" / "bin" / "python").is_file():
    pytest.skip("no .venv-rcss (the server's own venv, mujoco 3.5.0): run scripts/rcss-server-env.sh",
                allow_module_level=True)

STAND = {"Left_Hip_Pitch": -0.2, "Left_Knee_Pitch": 0.4, "Left_Ankle_Pitch": -0.2,
         "Right_Hip_Pitch": -0.2, "Right_Knee_Pitch": 0.4, "Right_Ankle_Pitch": -0.2}
LEG_KP, OTHER_KP, KD = 200.0, 50.0, 2.0  # legs at kp 100 hold ~2.3 s, then the T1 tips forward
_numbers = itertools.count(1)


@pytest.fixture(scope="module")
def server():
    with spawn_server() as running:
        yield running


@pytest.fixture
def link(server):
    with RcssLink().connect(port=server.port) as joined:
        joined.init("T1", "gaitgen", next(_numbers))
        yield joined


def _gains(joints):
    kp = {j: LEG_KP if any(k in j for k in ("Hip", "Knee", "Ankle")) else OTHER_KP for j in joints}
    return kp, {j: KD for j in joints}


def test_init_and_perceive_give_the_robot_files_joints_and_the_imu(link):
    joints = load_joint_map("T1").joints
    first = link.perceive()
    assert len(first.joints) == 23 and set(first.joints) == set(joints) == set(first.joint_velocities)
    assert first.gyro is not None and len(first.gyro) == 3
    assert first.accelerometer is not None and len(first.accelerometer) == 3
    assert first.torso_pos is not None and 0.6 < first.torso_pos[2] < 0.7  # dropped standing on the touchline
    assert first.play_mode == "BeforeKickOff" and link.side == "left"
    assert link.perceive() is first  # the same cycle until answered
    times = [first.time]
    for _ in range(5):
        link.sync()
        times.append(link.perceive().time)
    steps = [b - a for a, b in itertools.pairwise(times)]
    assert all(s == pytest.approx(0.02, abs=0.011) for s in steps), times
    assert times[-1] - times[0] == pytest.approx(0.1, abs=0.011)


def test_a_bent_knee_stand_holds_for_2_s(link):
    joints = link.joint_map.joints
    pose = {j: STAND.get(j, 0.0) for j in joints}
    kp, kd = _gains(joints)
    placed = place(link, -1.0, 0.0, 0.0, hold={j: (pose[j], 0.0, kp[j], kd[j], 0.0) for j in joints})
    assert placed.torso_pos[0] == pytest.approx(-1.0, abs=0.1) and placed.torso_pos[1] == pytest.approx(0.0, abs=0.1)
    episode = drive(link, lambda perception: pose, 2.0, kp, kd)
    assert not episode.fell, episode.torso[-1]
    assert episode.cycles == 100 and episode.times[-1] == pytest.approx(2.0, abs=0.011)
    assert episode.torso.shape == (101, 3) and episode.end[2] > 0.6
    assert episode.distance_m < 0.1
    knees = link.perceive().joints
    assert knees["Left_Knee_Pitch"] == pytest.approx(0.4, abs=0.1)


def test_a_limp_robot_falls_within_5_s(link):
    joints = link.joint_map.joints
    place(link, -3.0, 2.0, 90.0)
    zeros = {j: 0.0 for j in joints}
    episode = drive(link, lambda perception: zeros, 5.0, zeros, zeros, stop_on_fall=True)
    assert episode.fell and episode.fell_at is not None and episode.fell_at < 5.0
    assert episode.end[2] < 0.5 * episode.start[2]


def test_act_rejects_an_unknown_joint_and_the_link_goes_on(link):
    with pytest.raises(UsageError, match="Left_Knee_Pich"):
        link.act({"Left_Knee_Pich": (0.0, 0.0, 10.0, 1.0, 0.0)})
    with pytest.raises(UsageError, match="finite"):
        link.act({"Left_Knee_Pitch": (math.nan, 0.0, 10.0, 1.0, 0.0)})
    before = link.perceive().time
    link.sync()
    assert link.perceive().time > before


def test_connecting_where_nobody_listens_is_a_one_line_error():
    with pytest.raises(UsageError) as error:
        RcssLink().connect(port=free_port(), timeout=2.0)
    assert "connection refused" in str(error.value) and "\n" not in str(error.value)


def test_a_refused_init_is_a_lost_connection(link, server):
    failure: list[BaseException] = []

    def join_twice() -> None:
        with RcssLink().connect(port=server.port) as second:
            try:
                second.init("T1", "gaitgen", link.number)  # a number already on the field
            except RcssLost as error:
                failure.append(error)

    thread = threading.Thread(target=join_twice)
    thread.start()
    for _ in range(500):  # sync mode: the server moves on (and refuses) only as our agent answers
        if not thread.is_alive():
            break
        link.sync()
    thread.join(10.0)
    assert failure and "closed the connection" in str(failure[0]) and "\n" not in str(failure[0])


def test_a_missing_server_venv_is_a_usage_error():
    with pytest.raises(UsageError, match="rcss-server-env.sh"), spawn_server(python="/nonexistent/.venv-rcss/bin/python"):
        pass


def test_sexp_parse_and_format():
    assert parse("(time (now 1.5))(HJ (n q_llj1)(ax -2.0))") == [["time", ["now", "1.5"]], ["HJ", ["n", "q_llj1"], ["ax", "-2.0"]]]
    assert format_node("lle4", 22.918, 0.0, 200.0, 2, 0.0) == "(lle4 22.918 0.0 200.0 2 0.0)"
    for bad in ("(a (b)", "a)", "x (y)"):
        with pytest.raises(SExpError):
            parse(bad)
    with pytest.raises(UsageError):
        format_node("init", "two words")
