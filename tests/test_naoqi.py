"""naoqi-sim and deploy end to end: a real naoqi-sim subprocess on a free port, a real qi session, no mocks."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

qi = pytest.importorskip("qi")
qi.logging.setLevel(qi.logging.SILENT)  # before the first Session: no "[W] qi.path.sdklayout" line

ROOT = Path(__file__).resolve().parents[1]
WALK = ROOT / "tests" / "data" / "frontal-walk.json"
ENV = dict(os.environ, QI_LOG_LEVEL="silent")
MOTION = {"wakeUp", "rest", "setStiffnesses", "setAngles", "changeAngles", "angleInterpolation", "stopMove"}
FSR = "Device/SubDeviceList/LFoot/FSR/TotalWeight/Sensor/Value"


def free_port() -> int:
    with socket.socket() as so:
        so.bind(("127.0.0.1", 0))
        return so.getsockname()[1]


def gaitgen(*args: str) -> list[str]:
    return [sys.executable, "-m", "gaitgen.cli", *args]


class NaoqiSim:
    """A naoqi-sim process; `stop()` sends SIGINT and returns its --json summary."""

    def __init__(self, *options: str) -> None:
        self.url = f"tcp://127.0.0.1:{free_port()}"
        self.proc = subprocess.Popen(gaitgen("naoqi-sim", "--listen", self.url, "--json", *options),
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV, cwd=ROOT)
        while True:  # with --json, READY is on stderr: the summary is stdout's only line
            line = self.proc.stderr.readline()
            if not line:
                raise RuntimeError("naoqi-sim died: " + self.proc.stderr.read())
            if line.startswith("READY"):
                assert line.split()[1] == self.url
                break
        self.session = qi.Session()
        self.session.connect(self.url)
        self.motion = self.session.service("ALMotion")
        self.memory = self.session.service("ALMemory")

    def calls(self) -> list[str]:
        return list(self.memory.getData("gaitgen/Calls"))

    def kill(self) -> None:
        """After a failed test: no naoqi-sim left behind."""
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()

    def stop(self) -> dict:
        self.session.close()
        self.proc.send_signal(signal.SIGINT)
        out, err = self.proc.communicate(timeout=20)
        assert self.proc.returncode == 0, err
        return json.loads(out)


@pytest.fixture(scope="module")
def sim():
    nao = NaoqiSim()
    try:
        yield nao
    finally:
        nao.kill()


@pytest.fixture
def fresh():
    """A naoqi-sim of its own: a robot standing at the origin."""
    nao = NaoqiSim()
    try:
        yield nao
    finally:
        nao.kill()


STARVED_SHARE = 0.05  # a real-time run with more late ticks than this was starved by its host


def starved(*summaries: dict) -> bool:
    """Whether the host starved a real-time run: naoqi-sim's physics or deploy's loop late on more
    than STARVED_SHARE of its ticks, or the sim dropping time (a resync)."""
    return any(s.get("resyncs", 0) > 0 or s.get("late_ticks", 0) > STARVED_SHARE * max(s.get("ticks", 0), 1)
               for s in summaries)


def deploy_json(nao: NaoqiSim, result: Path, seconds: str) -> tuple[dict, dict]:
    """`gaitgen deploy RESULT --json` on `nao` for `seconds`, then naoqi-sim stopped: both summaries.
    A run that failed while the host starved it (both processes' own timing says so) runs once more
    on a fresh naoqi-sim: a walk that falls on an unloaded host still fails."""
    for attempt in (1, 2):
        done = subprocess.run(gaitgen("deploy", str(result), "--url", nao.url, "--seconds", seconds, "--json"),
                              capture_output=True, text=True, env=ENV, cwd=ROOT, timeout=60)
        served = nao.stop()
        try:
            run = json.loads(done.stdout)
        except json.JSONDecodeError:
            run = {}
        if done.returncode == 0 or attempt == 2 or not starved(served, run):
            break
        print(f"\nstarved by the host (deploy {run}, naoqi-sim {served}): once more")
        nao = NaoqiSim()
    try:
        assert done.returncode == 0, (done.stderr, "deploy", run, "naoqi-sim", served)
    finally:
        nao.kill()
    return run, served


def test_deploy_walks_as_far_as_replay(fresh) -> None:
    from gaitgen.playback.replay import replay
    from gaitgen.results import read_result

    run, served = deploy_json(fresh, WALK, "10")
    metrics, _ = replay(read_result(WALK), 10.0)
    print(f"\ndeploy {run}\nnaoqi-sim {served}\nreplay distance {metrics.distance_m[0]:.4f} m")
    assert not run["fell"] and not served["fell"]
    assert run["stopped_by"] == "time" and run["ticks"] >= 1050
    assert run["distance_m"] >= 0.8 * float(metrics.distance_m[0]) > 0.5


def test_sigint_fades_out_and_crouches(fresh) -> None:
    nao = fresh
    deploy = subprocess.Popen(gaitgen("deploy", str(WALK), "--url", nao.url, "--seconds", "30", "--json"),
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV, cwd=ROOT)
    deadline = time.time() + 30
    while nao.calls().count("setAngles") < 300 and time.time() < deadline:  # 3 s of ticks
        time.sleep(0.1)
    deploy.send_signal(signal.SIGINT)
    try:
        out, err = deploy.communicate(timeout=30)
    finally:
        if deploy.poll() is None:
            deploy.kill()
    assert deploy.returncode == 130, (out, err)  # interrupted: 130, the gait stopped softly first
    run = json.loads(out)
    assert run["stopped_by"] == "signal" and not run["fell"]
    assert 2.5 < run["seconds"] < 6.0
    time.sleep(1.0)  # limp: it must stay crouched
    assert nao.motion.getStiffnesses("Body") == [0.0] * 22
    assert nao.memory.getData("gaitgen/Fallen") is False
    assert nao.motion.getAngles("LKneePitch", True)[0] > 1.8  # crouched
    assert [c for c in nao.calls() if c in MOTION][-1] == "rest"
    assert not nao.stop()["fell"]


def test_out_of_range_result_is_refused_before_any_motion(sim, tmp_path) -> None:
    data = json.loads(WALK.read_text())
    data["gait"]["toml"] = data["gait"]["toml"].replace("LHipPitch = [0.02, 0.35]", "LHipPitch = [0.02, 1.5]")
    data["parameters"]["LHipPitch.amplitude"] = 1.2  # hip offset -0.61 +- 1.2 passes the range -1.54
    bad = tmp_path / "wide.json"
    bad.write_text(json.dumps(data))
    before = sim.calls()
    done = subprocess.run(gaitgen("deploy", str(bad), "--url", sim.url), capture_output=True, text=True, env=ENV,
                          cwd=ROOT, timeout=60)
    assert done.returncode == 2 and done.stdout == ""
    assert len(done.stderr.strip().splitlines()) == 1 and "HipPitch" in done.stderr and "range" in done.stderr
    assert sim.calls() == before  # not a single ALMotion call (a refusal comes before connecting)
    dry = subprocess.run(gaitgen("deploy", str(WALK), "--dry-run", "--json"), capture_output=True, text=True,
                         env=ENV, cwd=ROOT, timeout=60)
    plan = json.loads(dry.stdout)
    assert len(plan["first_second"]) == 100 and plan["joints"][0] == "LHipPitch"
    assert sim.calls() == before


def test_closed_loop_deploy_walks_as_far_as_its_replay(fresh) -> None:
    """The shipped frontal-robust live (frontal-feedback, evolved in the nominal world only, falls in most real-time deploys on a loaded machine): each tick reads its sensors from ALMemory and runs its feedback."""
    from gaitgen.playback.replay import replay
    from gaitgen.results import read_result

    nao = fresh
    done = subprocess.run(gaitgen("deploy", "frontal-robust", "--url", nao.url, "--seconds", "10", "--json"),
                          capture_output=True, text=True, env=ENV, cwd=ROOT, timeout=60)
    calls = nao.calls()
    served = nao.stop()
    assert done.returncode == 0, done.stderr
    run = json.loads(done.stdout)
    metrics, _ = replay(read_result("frontal-robust"), 10.0)
    print(f"\ndeploy {run}\nnaoqi-sim {served}\nclosed-loop replay distance {metrics.distance_m[0]:.4f} m")
    assert not metrics.fell[0]  # the shipped result walks its replay
    assert not run["fell"] and not served["fell"]
    assert run["stopped_by"] == "time" and run["ticks"] >= 1050
    assert calls.count("setAngles") == run["ticks"]
    assert run["distance_m"] >= 0.7 * float(metrics.distance_m[0]) > 0.5


def test_closed_loop_deploy_code_walks_a_simulated_nao_tick_by_tick() -> None:
    """Deploy's per-tick code (its job's keys, controller and joints) on naoqi-sim's physics
    (`SimNao`), stepped without wall time: the closed loop itself, free of the machine's load."""
    from gaitgen.naoqi.deploy import gait_job
    from gaitgen.naoqi.plan import make_plan, sent_joints
    from gaitgen.naoqi.simulator import SimNao
    from gaitgen.playback.replay import replay
    from gaitgen.results import read_result
    from gaitgen.robots import DEFAULT_ROBOT, load
    from gaitgen.sensing.state import columns

    robot = load(DEFAULT_ROBOT)
    result = read_result("frontal-feedback")
    metrics, _ = replay(result, 10.0)
    assert not metrics.fell[0]  # the shipped result walks its replay
    plan = make_plan(robot, result, 10.0)
    job = gait_job(plan)
    keys, joints = job.keys, sent_joints(result.gait, robot)
    assert {"LAnkleRoll", "RHipRoll"} <= set(joints) - set(result.gait.joints)  # moved by its reflexes only
    assert keys[:2] == [f"Device/SubDeviceList/InertialSensor/Angle{a}/Sensor/Value" for a in "XY"] and FSR in keys
    sim, wanted = SimNao(robot), columns(tuple(keys), job.controller.keys)
    index, motors = [sim.sensors.index[k] for k in keys], robot.joint_ids(list(joints))
    roll = robot.joint_ids(["LAnkleRoll"])[0]
    x0, offset = float(sim.data.qpos[0]), 0.0
    for k in range(len(plan.commands)):
        command = job.controller(k, sim.values[index][None, wanted])[0]
        offset = max(offset, abs(float(command[roll] - robot.stand_ctrl[roll])))
        sim.set_angles(motors, command[motors], 1.0)
        sim.tick()
        assert not sim.fallen_now, f"fell at tick {k}"
    assert offset > 1e-4  # the reflexes read the gyroscope and moved the ankle rolls
    assert float(sim.data.qpos[0]) - x0 >= 0.8 * float(metrics.distance_m[0]) > 0.5


def test_closed_loop_result_is_refused_without_its_sensor() -> None:
    """A robot that does not serve a key the gait's feedback reads: one line, exit 2, no motion call."""
    nao = NaoqiSim("--hide-key", FSR)
    try:
        before = nao.calls()
        done = subprocess.run(gaitgen("deploy", "frontal-feedback", "--url", nao.url), capture_output=True, text=True,
                              env=ENV, cwd=ROOT, timeout=60)
        assert done.returncode == 2 and done.stdout == "", done.stderr
        assert len(done.stderr.strip().splitlines()) == 1 and FSR in done.stderr and "refused" in done.stderr
        assert "RFoot" not in done.stderr  # only the missing key is named
        after = nao.calls()
        assert after[len(before):] == ["getBodyNames"] and not set(after) & MOTION  # nothing moved
        assert not nao.stop()["fell"]
    finally:
        nao.kill()
    dry = subprocess.run(gaitgen("deploy", "frontal-feedback", "--dry-run", "--json"), capture_output=True, text=True,
                         env=ENV, cwd=ROOT, timeout=60)
    plan = json.loads(dry.stdout)
    assert plan["closed_loop"] is True and FSR in plan["feedback_keys"]
    human = subprocess.run(gaitgen("deploy", "frontal-feedback", "--dry-run"), capture_output=True, text=True,
                           env=ENV, cwd=ROOT, timeout=60)
    assert "closed loop: below is only the CPG's open-loop part" in human.stdout


def test_motion_semantics(sim) -> None:
    motion, memory = sim.motion, sim.memory
    start = time.perf_counter()
    motion.wakeUp()
    assert 0.8 < time.perf_counter() - start < 1.6
    assert motion.getStiffnesses("Body") == [1.0] * 22
    motion.setAngles("HeadYaw", 0.5, 0.5)  # non-blocking
    motion.changeAngles(["HeadPitch"], [0.1], 0.5)
    assert abs(motion.getAngles("HeadYaw", False)[0] - 0.5) > 0.1  # the command moves at 50 % of max speed
    time.sleep(1.0)
    command, sensed = motion.getAngles("HeadYaw", False)[0], motion.getAngles("HeadYaw", True)[0]
    assert command == pytest.approx(0.5) and sensed == pytest.approx(0.5, abs=0.02)
    motion.setAngles("HeadYaw", 5.0, 1.0)  # clipped to the joint's range
    time.sleep(0.5)
    assert motion.getAngles("HeadYaw", False)[0] == pytest.approx(2.0857)
    motion.setAngles("RHipYawPitch", -0.2, 0.5)  # one motor with LHipYawPitch
    start = time.perf_counter()
    motion.angleInterpolation(["HeadYaw", "LShoulderPitch"], [[1.0, 0.0], [0.0]], [[0.5, 1.2], [1.2]], True)
    assert 1.1 < time.perf_counter() - start < 1.5  # blocks for its time
    assert motion.getAngles("LHipYawPitch", False)[0] == pytest.approx(-0.2)
    assert motion.getAngles("LHipYawPitch", True)[0] == pytest.approx(-0.2, abs=0.03)
    time.sleep(0.8)
    arm = motion.getAngles("LShoulderPitch", True)[0]
    assert abs(arm) < 0.08  # held forward, horizontal
    motion.setStiffnesses("LArm", 0.0)
    assert motion.getStiffnesses(["LShoulderPitch", "RShoulderPitch"]) == [0.0, 1.0]
    time.sleep(1.5)
    assert motion.getAngles("LShoulderPitch", True)[0] > arm + 0.3  # limp: the arm falls
    assert motion.getBodyNames("LLeg")[0] == "LHipYawPitch" and len(motion.getBodyNames("Body")) == 22
    assert motion.moveIsActive() is False and motion.stopMove() is None
    x, y, theta = motion.getRobotPosition(True)
    assert abs(x) < 0.05 and abs(y) < 0.05 and abs(theta) < 0.1
    with pytest.raises(RuntimeError, match="unknown joint name LToe"):
        motion.setAngles(["HeadYaw", "LToe"], [0.0, 0.0], 0.1)
    with pytest.raises(RuntimeError, match="unknown key"):
        memory.getData("Device/SubDeviceList/Nope")
    keys = ["Device/SubDeviceList/InertialSensor/AngleY/Sensor/Value", FSR, "gaitgen/Fallen"]
    pitch, weight, fallen = memory.getListData(keys)
    assert abs(pitch) < 0.7 and 1.5 < weight < 4.0 and fallen is False  # leaning: head and arm moved, hips yawed


def test_docs_example_runs(sim) -> None:
    done = subprocess.run([sys.executable, str(ROOT / "docs" / "qi_example.py"), sim.url], capture_output=True,
                          text=True, env=ENV, timeout=60)
    assert done.returncode == 0, done.stderr
    lines = dict(line.split(" ", 1) for line in done.stdout.strip().splitlines()[:1])
    assert float(lines["HeadYaw"].split()[0]) == pytest.approx(0.5, abs=0.03)
    weight = float(done.stdout.strip().splitlines()[1].split()[-2])
    assert 1.5 < weight < 4.0


def test_bad_urls_and_a_hung_robot(sim) -> None:
    for listen in ("http://127.0.0.1:9559", sim.url):  # malformed; port in use
        done = subprocess.run(gaitgen("naoqi-sim", "--listen", listen), capture_output=True, text=True, env=ENV,
                              timeout=60)
        assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1, done.stderr
    nothing = f"tcp://127.0.0.1:{free_port()}"
    done = subprocess.run(gaitgen("deploy", str(WALK), "--url", nothing), capture_output=True, text=True, env=ENV,
                          cwd=ROOT, timeout=60)
    assert done.returncode == 2 and "cannot connect" in done.stderr
    sim.proc.send_signal(signal.SIGSTOP)  # hung: it accepts nothing, answers nothing
    try:
        done = subprocess.run(gaitgen("deploy", str(WALK), "--url", sim.url, "--timeout", "0.5"),
                              capture_output=True, text=True, env=ENV, cwd=ROOT, timeout=60)
    finally:
        sim.proc.send_signal(signal.SIGCONT)
    assert done.returncode == 1 and "did not answer" in done.stderr, done.stderr


def test_naoqi_sim_films_the_robot_when_asked(tmp_path) -> None:
    video = tmp_path / "served.mp4"
    done = subprocess.run(gaitgen("naoqi-sim", "--listen", f"tcp://127.0.0.1:{free_port()}", "--seconds", "2",
                                  "--video", str(video), "--json"), capture_output=True, text=True, env=ENV,
                          cwd=ROOT, timeout=120)
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout.strip().splitlines()[-1])
    assert summary["video"] == str(video) and summary["video_frames"] == 50  # 2 s at 25 frames/s
    import imageio.v3 as iio

    film = iio.imread(video)
    assert film.shape[0] == 50 and film.std() > 5  # real pictures, not a blank canvas
    bad = subprocess.run(gaitgen("naoqi-sim", "--video", str(tmp_path / "served.avi")), capture_output=True,
                         text=True, env=ENV, cwd=ROOT, timeout=60)
    assert bad.returncode == 2 and "--video must end in .mp4" in bad.stderr and not (tmp_path / "served.avi").exists()


def test_deploy_drives_a_schedule_with_the_drive_controller(fresh) -> None:
    """`gaitgen deploy --schedule`: the `Driver` that `gaitgen drive` simulates, one command a tick on the robot."""
    nao = fresh
    done = subprocess.run(gaitgen("deploy", "--schedule", "0:forward 4:stop", "--url", nao.url, "--seconds", "7",
                                  "--json"), capture_output=True, text=True, env=ENV, cwd=ROOT, timeout=60)
    calls = nao.calls()
    served = nao.stop()
    assert done.returncode == 0, done.stderr
    run = json.loads(done.stdout)
    assert run["gait"] == "drive" and not run["fell"] and not served["fell"]
    assert run["stopped_by"] == "time" and calls.count("setAngles") == run["ticks"] >= 700
    assert run["distance_m"] > 0.8  # 4 s of the shipped forward walk (about 0.45 m/s once faded in)
    assert abs(run["distance_after_stop_m"] - run["distance_m"]) < 0.1  # it had stopped: the schedule's stop at 4 s
    both = subprocess.run(gaitgen("deploy", "frontal", "--schedule", "0:forward", "--url", nao.url),
                          capture_output=True, text=True, env=ENV, cwd=ROOT, timeout=60)
    assert both.returncode == 2 and "either RESULT.json or --schedule" in both.stderr


def test_a_schedule_out_of_range_is_refused_by_the_same_check_before_any_motion(sim) -> None:
    """`deploy --schedule` runs deploy RESULT's refusal (`plan.check_stream`) on its whole stream before
    connecting. tests/data/lateral-left-past-its-hip-roll.json is a real lateral walk (the one shipped
    before the perturbed-start checks) whose CPG asks RHipRoll past its range."""
    from gaitgen.drive.schedule import read_schedule
    from gaitgen.errors import UsageError
    from gaitgen.naoqi.schedule import schedule_plan
    from gaitgen.results import read_result
    from gaitgen.robots import DEFAULT_ROBOT, load

    past = ROOT / "tests" / "data" / "lateral-left-past-its-hip-roll.json"
    before = sim.calls()
    result = subprocess.run(gaitgen("deploy", str(past), "--url", sim.url), capture_output=True, text=True,
                            env=ENV, cwd=ROOT, timeout=120)
    assert result.returncode == 2 and result.stdout == "", result.stderr
    assert "RHipRoll to 0.428 rad, outside its range [-0.7905, 0.3794]" in result.stderr
    with pytest.raises(UsageError) as refused:  # the same walk as a schedule's "left"
        schedule_plan(load(DEFAULT_ROBOT), read_schedule("0:left"), 6.0, {}, {"left": read_result(past)})
    scheduled = str(refused.value)
    assert len(scheduled.splitlines()) == 1 and "--schedule command left" in scheduled
    same = lambda err: err.split(": the gait sends ", 1)[1].split(" (first at")[0]  # noqa: E731
    assert same(scheduled) == same(result.stderr)  # one check, one wording
    assert sim.calls() == before  # nothing was sent


def _limp_until_fallen(nao: NaoqiSim) -> None:
    """Push it over: every motor limp (stiffness 0), then wait for naoqi-sim's fall flag."""
    nao.motion.setStiffnesses("Body", 0.0)
    deadline = time.time() + 10
    while not nao.memory.getData("gaitgen/Fallen") and time.time() < deadline:
        time.sleep(0.1)
    assert nao.memory.getData("gaitgen/Fallen") is True


def test_deploy_refuses_a_robot_that_is_not_standing(fresh) -> None:
    """Fallen: one line, exit 2, and no wakeUp (it would stand the robot up by force); only getBodyNames."""
    nao = fresh
    _limp_until_fallen(nao)
    before = nao.calls()
    done = subprocess.run(gaitgen("deploy", str(WALK), "--url", nao.url), capture_output=True, text=True, env=ENV,
                          cwd=ROOT, timeout=60)
    assert done.returncode == 2 and done.stdout == "", done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and "is not upright on its feet" in done.stderr
    assert nao.url in done.stderr and "deg from upright" in done.stderr
    assert nao.calls()[len(before):] == ["getBodyNames"]


def test_posture_fault_reads_tilt_and_feet() -> None:
    from gaitgen.naoqi.deploy import posture_fault

    assert posture_fault(0.0, 0.17, 5.3, 5.3) is None  # naoqi-sim's stand pose leans 10 deg
    assert posture_fault(0.0, -0.01, 5.3, 5.3) is None  # crouched (after rest)
    assert "deg from upright" in posture_fault(-3.13, 1.29, 2.6, 5.3)  # lying, feet still touching
    assert "lying, sitting or held up" in posture_fault(0.0, 0.0, 0.3, 5.3)  # upright but held in the air


def test_a_fall_during_deploy_ends_it_with_exit_1_and_the_summary(fresh) -> None:
    nao = fresh
    deploy = subprocess.Popen(gaitgen("deploy", str(WALK), "--url", nao.url, "--seconds", "30", "--json"),
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV, cwd=ROOT)
    try:
        deadline = time.time() + 30
        while nao.calls().count("setAngles") < 200 and time.time() < deadline:  # 2 s of ticks
            time.sleep(0.1)
        nao.motion.setStiffnesses("Body", 0.0)  # a push it cannot take: limp, it falls
        out, err = deploy.communicate(timeout=30)
    finally:
        if deploy.poll() is None:
            deploy.kill()
    assert deploy.returncode == 1, (out, err)
    run = json.loads(out)  # the summary still prints
    assert run["fell"] is True and run["stopped_by"] == "fall" and run["seconds"] < 10
    assert len(err.strip().splitlines()) == 1 and "fell" in err
    assert [c for c in nao.calls() if c in MOTION][-1] == "rest"  # stopped: no gait command after the rest


def test_naoqi_sim_json_is_stdout_s_only_line_and_qi_logs_go_to_stderr() -> None:
    """qi's own log lines (asked for: QI_LOG_LEVEL=info) go to stderr; without QI_LOG_LEVEL there are none."""
    for env in (dict(ENV, QI_LOG_LEVEL="info"), {k: v for k, v in ENV.items() if k != "QI_LOG_LEVEL"}):
        url = f"tcp://127.0.0.1:{free_port()}"
        proc = subprocess.Popen(gaitgen("naoqi-sim", "--listen", url, "--seconds", "4", "--json"),
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=ROOT)
        try:
            lines = []
            while not (lines and lines[-1].startswith("READY")):
                lines.append(proc.stderr.readline())
                assert lines[-1], "naoqi-sim died: " + "".join(lines)
            session = qi.Session()
            session.connect(url)
            assert len(session.service("ALMotion").getBodyNames("Body")) == 22
            session.close()
            out, err = proc.communicate(timeout=30)
        finally:
            if proc.poll() is None:
                proc.kill()
        assert proc.returncode == 0, err
        assert json.loads(out)["ticks"] == 400 and out.count("\n") == 1  # exactly one JSON object
        logs = "".join(lines) + err
        assert ("qimessaging" in logs) == (env.get("QI_LOG_LEVEL") == "info"), logs


def test_a_port_in_use_is_refused_in_one_full_line(sim) -> None:
    done = subprocess.run(gaitgen("naoqi-sim", "--listen", sim.url, "--json"), capture_output=True, text=True,
                          env=ENV, cwd=ROOT, timeout=60)
    assert done.returncode == 2 and done.stdout == "", done.stderr
    line = done.stderr.strip()
    assert len(line.splitlines()) == 1 and line == f"error: cannot listen on {sim.url}: bind: Address already in use"


def test_a_gait_naming_joints_by_role_is_deployed_under_the_robot_s_names(fresh, tmp_path) -> None:
    """Gait files name joints by role (left_knee); ALMotion knows only LKneePitch. The tests' walk with
    its gait's joints renamed to their roles (the same result) deploys as the original does."""
    import re

    from gaitgen.robots import biped

    roles = {name: role for role, name in biped("nao-h25").roles.items()}
    pattern = re.compile(r"\b(" + "|".join(map(re.escape, roles)) + r")\b")

    def by_roles(text: str) -> str:
        return pattern.sub(lambda m: roles[m.group(1)], text)

    data = json.loads(WALK.read_text())
    data["gait"]["toml"] = by_roles(data["gait"]["toml"])
    for table in ("parameters", "offsets"):
        data[table] = {by_roles(k): v for k, v in data[table].items()}
    assert "left_knee" in data["gait"]["toml"] and "LKneePitch" not in json.dumps(data)
    by_role = tmp_path / "by-role.json"
    by_role.write_text(json.dumps(data))
    run, served = deploy_json(fresh, by_role, "3")
    assert not run["fell"] and not served["fell"] and run["stopped_by"] == "time", run
    assert run["distance_m"] > 0.5, run
