"""A trained policy (stable-baselines3's PPO on the vector environment) as a result.

The claims checked: PPO trains on `WalkVecEnv` (a few thousand steps, both action spaces) and its
policy file is read back; the policy's replay through its `Controller` in gaitgen's closed loop
gives, to rounding, the return of the same policy's episode in the environment (so the
yardsticks score what training saw); `gaitgen replay`, `robustness` and `transfer` run a policy
and report its budget in simulated steps; a policy file with a fault is refused in one line.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

sb3 = pytest.importorskip("stable_baselines3", reason="the rl extra: pip install 'gaitgen[rl]'")

from gymnasium.vector import AutoresetMode
from stable_baselines3.common.logger import Logger

from gaitgen.cli import main
from gaitgen.envs import WalkEnv, WalkVectorEnv
from gaitgen.envs.policy import read_policy, write_policy
from gaitgen.envs.sb3 import WalkVecEnv
from gaitgen.playback.replay import replay
from gaitgen.robots import load

EPISODE_S = 1.5


def _train(tmp: Path, action: str, steps: int = 2048, accelerometer: bool = False, gait: str = "frontal") -> Path:
    venv = WalkVecEnv(WalkVectorEnv(8, action=action, gait=gait, episode_s=EPISODE_S, accelerometer=accelerometer,
                                    autoreset_mode=AutoresetMode.SAME_STEP))
    model = sb3.PPO("MlpPolicy", venv, n_steps=64, batch_size=256, n_epochs=2, seed=0, device="cpu")
    model.set_logger(Logger(folder=None, output_formats=[]))  # no /tmp/SB3-<time> folder a run
    model.learn(steps)
    assert venv.steps_simulated >= steps * load("nao-h25").control_substeps * 0.9  # restarts run no physics
    assert venv.episode_returns, "no episode ended"
    path = tmp / f"{gait}-{action}" / "policy.json"
    write_policy(path, model, venv.envs.batch.setup, load("nao-h25"), {"steps_simulated": venv.steps_simulated})
    venv.close()
    return path


def _env_episode(policy, env: WalkEnv, options: dict | None = None) -> tuple[float, bool]:
    """The policy's deterministic episode in the environment (reset with seed 0): its return, whether it fell."""
    obs, _ = env.reset(seed=0, options=options)
    total, done = 0.0, False
    while not done:
        obs, reward, terminated, truncated, _ = env.step(policy.predict(obs[None])[0])
        total, done = total + reward, terminated or truncated
    env.close()
    return total, bool(terminated)


@pytest.fixture(scope="module")
def policies(tmp_path_factory) -> dict[str, Path]:
    tmp = tmp_path_factory.mktemp("policies")
    return {action: _train(tmp, action) for action in ("joints", "cpg")}


@pytest.mark.parametrize("action", ["joints", "cpg"])
def test_a_policys_replay_is_its_episode_in_the_environment(policies: dict[str, Path], action: str) -> None:
    policy = read_policy(policies[action])
    metrics, traj = replay(policy, EPISODE_S)
    assert traj.steps_simulated > 0
    total, fell = _env_episode(policy, WalkEnv(action=action, episode_s=EPISODE_S, accelerometer=False))
    assert metrics.row(0)["fitness"] == pytest.approx(total, rel=1e-9, abs=1e-12)
    assert bool(metrics.row(0)["fell"]) == fell


def test_the_cpg_policy_starts_from_the_evolved_walk(tmp_path: Path) -> None:
    """An untrained policy's mean action is near zero: it walks as the result it modulates."""
    venv = WalkVecEnv(WalkVectorEnv(2, action="cpg", episode_s=EPISODE_S, accelerometer=False,
                                    autoreset_mode=AutoresetMode.SAME_STEP))
    model = sb3.PPO("MlpPolicy", venv, seed=1, device="cpu", n_steps=16, batch_size=32)
    path = tmp_path / "untrained.json"
    write_policy(path, model, venv.envs.batch.setup, load("nao-h25"), {})
    venv.close()
    speed = replay(read_policy(path), 3.0)[0].row(0)["speed_mps"]
    assert speed > 0.3  # the shipped frontal walk, nearly unchanged


def test_replay_robustness_and_transfer_run_a_policy(policies: dict[str, Path], tmp_path: Path, capsys) -> None:
    path = str(policies["cpg"])
    assert main(["replay", path, "--seconds", "2", "--trials", "2", "--json", "--video", str(tmp_path / "p.mp4")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["steps_simulated"] > 0 and out["video_frames"] > 0 and not out["fell"]
    assert out["trials"] == 2 and out["survived"] == 2  # perturbed starts, as for a result
    assert main(["robustness", path, "--seconds", "2", "--json", "--out", str(tmp_path / "r")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["total"] >= 200 and out["steps_simulated"] > out["total"] * 200
    pytest.importorskip("pybullet")
    assert main(["transfer", path, "--engine", "pybullet", "--seconds", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["mujoco"]["distance_m"] > 0.3 and out["pybullet"]["distance_m"] != out["mujoco"]["distance_m"]


def _refused(capsys, *argv: str) -> str:
    assert main(list(argv)) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    return err


def test_a_faulty_policy_file_is_refused_in_one_line(policies: dict[str, Path], tmp_path: Path, capsys) -> None:
    data = json.loads(policies["joints"].read_text())
    cases = {
        "model": ({**data, "model": "gone.zip"}, "missing"),
        "algorithm": ({**data, "algorithm": "DQN"}, "unknown algorithm"),
        "setup": ({**data, "setup": {**data["setup"], "action": "torques"}}, "bad setup"),
        "robot": ({**data, "robot": "t1"}, "t1"),
        "accelerometer": ({**data, "setup": {**data["setup"], "accelerometer": True}}, "accelerometer"),
    }
    for name, (faulty, says) in cases.items():
        path = policies["joints"].parent / f"{name}.json"
        path.write_text(json.dumps(faulty))
        assert says in _refused(capsys, "replay", str(path)), name
    # a command that runs results only names what a policy is for
    assert "trained policy" in _refused(capsys, "export", str(policies["joints"]), "--motion", str(tmp_path / "m.motion"))
    assert not (tmp_path / "m.motion").exists()


def test_a_policy_resumes_training_where_its_budget_stopped(tmp_path: Path, monkeypatch) -> None:
    """The experiment's trainer: snapshots at each mark; a second call with a larger budget continues;
    nothing is left in the temporary directory (stable-baselines3's default logger makes a folder)."""
    import tempfile

    from gaitgen.envs.batch import Setup
    from gaitgen.experiments.ppo import train

    temp = tmp_path / "temp"
    temp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(temp))
    setup = Setup(action="cpg", episode_s=EPISODE_S, accelerometer=False)
    first = train(setup, 0, 6.0, tmp_path / "run", envs=4, marks=2)
    assert [s["mark"] for s in first["snapshots"]] == [0, 1, 2] and first["wall_s"] >= 6.0
    again = train(setup, 0, 9.0, tmp_path / "run", envs=4, marks=3)  # marks every 3 s: the next one is 3
    assert [s["mark"] for s in again["snapshots"]] == [0, 1, 2, 3] and again["steps"] > first["steps"]
    assert again["ticks"] > first["ticks"]
    assert np.isfinite(replay(read_policy(tmp_path / "run" / "policy.json"), 1.0)[0].row(0)["fitness"])
    assert not list(temp.glob("SB3-*"))


def test_the_rl_vs_evolution_experiment_end_to_end(tmp_path: Path, capsys) -> None:
    """A tiny budget: every method trains, every kept walk is replayed, one curve row a mark."""
    out = tmp_path / "rl"
    argv = ["experiment", "rl-vs-evolution", "--budget", "0.08", "--runs", "1", "--marks", "1", "--envs", "4",
            "--validate", "1", "--out", str(out), "--json"]
    assert main(argv) == 0
    summary = json.loads(capsys.readouterr().out)
    assert set(summary["methods"]) == {"cma", "ppo-joints", "ppo-cpg"}
    rows = (out / "curves.csv").read_text().splitlines()
    methods = [r.split(",")[0] for r in rows[1:]]
    assert methods.count("cma") == 1 and methods.count("ppo-joints") == 2  # PPO: its untrained policy too
    assert summary["methods"]["ppo-cpg"]["best_speed_min_mps"] > 0.2  # it starts from the evolved walk
    assert (out / "rl_vs_evolution.png").stat().st_size > 10_000
    assert "--methods" in _refused(capsys, "experiment", "rl-vs-evolution", "--methods", "sac", "--out",
                                   str(tmp_path / "never"))
    assert not (tmp_path / "never").exists()


def test_a_walk_engine_policy_observes_the_command_in_replay_as_in_training(tmp_path: Path) -> None:
    """A policy on the walk engine's task: its replay on the validation schedule scores what the same
    policy's episode on that schedule returns in the environment."""
    path = _train(tmp_path, "joints", gait="walk")
    policy = read_policy(path)
    metrics, _ = replay(policy, EPISODE_S)
    config = policy.episode(EPISODE_S)
    env = WalkEnv(gait="walk", action="joints", episode_s=EPISODE_S, accelerometer=False)
    total, _ = _env_episode(policy, env, {"commands": config.commands})
    assert env.batch.score.schedules[0] == config.commands
    assert metrics.row(0)["fitness"] == pytest.approx(total, rel=1e-9, abs=1e-12)


def test_gaitgen_train_writes_a_policy_that_replays_and_continues(tmp_path: Path, capsys) -> None:
    out = tmp_path / "ppo"
    argv = ["train", "--action", "cpg", "--budget", "0.05", "--envs", "4", "--marks", "1", "--episode", "1.5",
            "--out", str(out), "--json"]
    assert main(argv) == 0
    first = json.loads(capsys.readouterr().out)
    assert first["snapshots"] == 2 and first["steps_simulated"] > 0
    assert main(["replay", first["policy"], "--seconds", "1", "--json"]) == 0
    assert not json.loads(capsys.readouterr().out)["fell"]
    argv[argv.index("--budget") + 1] = "0.1"  # a larger budget continues the same run
    assert main(argv) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["ticks"] > first["ticks"] and again["snapshots"] == 3
    for bad, says in ((["train", "walk", "--action", "cpg"], "limit-cycle"),
                      (["train", "--action", "joints", "--out", str(out)], "other settings"),
                      (["train", "--budget", "0"], "--budget")):
        assert says in _refused(capsys, *bad)


def test_the_experiment_trains_on_the_robot_it_is_given(tmp_path: Path, capsys) -> None:
    out = tmp_path / "t1"
    assert main(["experiment", "rl-vs-evolution", "--robot", "t1", "--methods", "ppo-cpg", "--budget", "0.03",
                 "--runs", "1", "--marks", "1", "--envs", "2", "--validate", "1", "--out", str(out), "--json"]) == 0
    capsys.readouterr()
    assert json.loads((out / "ppo-cpg" / "s41" / "policy.json").read_text())["robot"] == "t1"
