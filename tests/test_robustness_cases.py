"""`gaitgen robustness --case`: one case of the suite picked by name, and filmed in its world."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from gaitgen.checks.robustness import select, suite
from gaitgen.cli import main
from gaitgen.errors import UsageError
from gaitgen.results import read_result
from gaitgen.sim.render import frames

WALK = Path(__file__).parent / "data" / "frontal-walk.json"


def test_a_case_is_picked_by_its_name_or_a_part_of_it_the_nominal_one_first() -> None:
    cases = suite(read_result(WALK), 3.0)
    assert [c.name for c in select(cases, "bump/1.5cm")] == ["nominal", "bump/1.5cm"]
    backs = select(cases, "push/back/")
    assert backs[0].name == "nominal" and len(backs) == 1 + 6 * 4  # six impulses at four phases
    assert all(c.direction == "back" for c in backs[1:])  # not back-left: a part of the name, not of a word
    assert select(cases, "nominal") == cases[:1]
    with pytest.raises(UsageError, match=r"--case bump/1\.5: no case .*did you mean bump/1\.5cm\?"):
        select(cases, "bump/1.5")


def test_a_case_s_video_shows_its_world(tmp_path, capsys) -> None:
    video = tmp_path / "bump.mp4"
    assert main(["robustness", str(WALK), "--case", "bump/2cm", "--seconds", "1", "--video", str(video),
                 "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert [c["name"] for c in s["cases"]] == ["nominal", "bump/2cm"] and s["video_frames"] > 20
    assert video.stat().st_size > 10_000
    result = read_result(WALK)
    world = select(suite(result, 1.0), "bump/2cm")[1].world
    stand = result.robot.model.qpos0.copy()
    plain, = frames(result.robot, [stand], 160, 120)
    bumpy, = frames(result.robot, [stand], 160, 120, model=world.model(result.robot))
    assert not np.array_equal(plain, bumpy)  # the boxes are drawn


@pytest.mark.parametrize("extra, words", [
    (["--video", "{tmp}/x.mp4"], "--video films one case: name it with --case"),
    (["--case", "bump", "--video", "{tmp}/x.mp4"], "--video films one case; --case bump names 4"),
    (["--case", "wind"], "--case wind: no case of the suite is named so"),
])
def test_a_bad_case_is_one_line_and_exit_2_and_writes_nothing(extra, words, tmp_path, capsys) -> None:
    argv = ["robustness", str(WALK), "--seconds", "1", *(a.format(tmp=tmp_path) for a in extra)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1 and not (tmp_path / "x.mp4").exists()
