"""A user's ordinary mistakes: exit 2, one line naming the problem, nothing written."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from gaitgen.cli import main


def _refused(capsys, *argv: str) -> str:
    assert main(list(argv)) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    return err


def test_a_negative_seed_is_refused_before_anything_is_written(tmp_path: Path, capsys) -> None:
    err = _refused(capsys, "evolve", "frontal", "--seed", "-1", "--out", str(tmp_path / "run"))
    assert "--seed" in err
    assert not (tmp_path / "run").exists()


def test_a_snapshot_larger_than_the_framebuffer_is_refused(tmp_path: Path, capsys) -> None:
    err = _refused(capsys, "snapshot", "--out", str(tmp_path / "a.png"), "--width", "1920", "--height", "1080")
    assert "--width" in err and "1280" in err
    assert not (tmp_path / "a.png").exists()


@pytest.mark.parametrize("argv, needle", [
    (["sprint", "tests/data/frontal-walk.json", "--factor", "1.5"], "--factor"),
    (["sprint", "tests/data/frontal-walk.json", "--hold", "2"], "--hold"),
    (["arm-sync", "--seconds", "2"], "--seconds"),
])
def test_experiments_check_their_options_before_writing(tmp_path: Path, capsys, argv, needle) -> None:
    out = tmp_path / "deep" / "out"
    err = _refused(capsys, "experiment", *argv, "--out", str(out))
    assert needle in err
    assert not (tmp_path / "deep").exists()


def test_the_default_run_directory_names_the_oscillator(tmp_path: Path, capsys, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    tiny = ["--generations", "1", "--population", "4", "--episode", "0.3", "--validate", "0.3", "--json"]
    assert main(["evolve", "frontal", *tiny]) == 0
    assert main(["evolve", "frontal", "--oscillator", "sine", *tiny]) == 0  # not "holds a run, pass --resume"
    capsys.readouterr()
    assert sorted(p.name for p in (tmp_path / "runs").iterdir()) == ["frontal-cma-limit-cycle-s0", "frontal-cma-sine-s0"]


FRONTAL = (Path(__file__).resolve().parents[1] / "src" / "gaitgen" / "gaits" / "frontal.toml").read_text()
IN_LEG = '[[network.connection]]\njoints = ["left_hip_pitch", "left_knee"]'


@pytest.mark.parametrize("text, needle", [
    (FRONTAL.replace("mirror = true", "mirorr = true"), "network.mirorr: unknown key (did you mean mirror?)"),
    (FRONTAL + "\n[fitnes]\nheading_weight = 1.0\n", "fitnes: unknown key (did you mean fitness?)"),
    (FRONTAL + "\n[fitness]\nenergy_weight = 1.0\n", "fitness.energy_weight: unknown key"),
    (FRONTAL.replace("left_knee = [0.02, 0.40]", "left_kneee = [0.02, 0.40]"),
     "genes.amplitude.left_kneee: not a joint of network.joints (did you mean left_knee?)"),
    (FRONTAL.replace(IN_LEG, IN_LEG.replace('"left_knee"]', '"left_hip_roll"]')),
     "network.connection[0].joints: left_hip_roll is not a joint of network.joints"),
    (FRONTAL.replace(IN_LEG, IN_LEG + "\nb = 0.3"), "network.connection[0].b: unknown key"),
    (FRONTAL.replace("left_knee = [0.4, 1.5]", "left_knee = [0.4, 3.0]"),
     "genes.offset.left_knee: offsets [0.4, 3] reach outside the joint's range"),
    (FRONTAL.replace("left_hip_pitch = [0.02, 0.35]", "left_hip_pitch = [-0.1, 0.35]"),
     "genes.amplitude.left_hip_pitch[0]: must be >= 0"),
    (FRONTAL.replace("tau = [0.045, 0.11]", 'tau = "fast"'), "genes.tau: must be a list"),
])
def test_gait_file_mistakes_name_their_key(tmp_path: Path, capsys, text: str, needle: str) -> None:
    path = tmp_path / "mine.toml"
    path.write_text(text)
    err = _refused(capsys, "gaits", "check", str(path))
    assert needle in err and str(path) in err, err
    err = _refused(capsys, "evolve", str(path), "--out", str(tmp_path / "run"))
    assert needle in err
    assert not (tmp_path / "run").exists()


def test_gaits_list_show_and_check(tmp_path: Path, capsys) -> None:
    assert main(["gaits", "list", "--json"]) == 0
    names = [g["name"] for g in json.loads(capsys.readouterr().out)["gaits"]]
    assert {"frontal", "lateral-left", "lateral-right"} <= set(names)
    assert main(["gaits", "show", "frontal"]) == 0
    copy = tmp_path / "copy.toml"
    copy.write_text(capsys.readouterr().out)
    assert copy.read_text() == FRONTAL
    assert main(["gaits", "check", str(copy), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["genes"] == {"limit-cycle": 11, "sine": 9, "fourier": 15}
    assert "unknown gait 'nope'" in _refused(capsys, "gaits", "show", "nope")


def test_a_result_edited_outside_its_ranges_is_refused_not_clamped(tmp_path: Path, capsys) -> None:
    data = json.loads((Path(__file__).parent / "data" / "frontal-walk.json").read_text())
    data["parameters"]["tau"] = -1.0
    path = tmp_path / "edited.json"
    path.write_text(json.dumps(data))
    err = _refused(capsys, "replay", str(path), "--seconds", "1")
    assert "parameters.tau = -1 is outside the gait's range [0.045, 0.11]" in err
