"""`gaitgen report`: the page opens in headless Chromium, every image loads, numbers match best.json."""

import html
import json
import re
import shutil
import subprocess
import tomllib

import numpy as np
import pytest

from gaitgen.cli import main
from gaitgen.report import html as report
from gaitgen.sim.render import save_video

CHROMIUM = shutil.which("chromium")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A real (tiny) evolve run, plus a small video beside it."""
    out = tmp_path_factory.mktemp("report") / "run"
    argv = ["evolve", "frontal", "--generations", "2", "--population", "4", "--episode", "1", "--validate", "1",
            "--workers", "1", "--out", str(out), "--json"]
    assert main(argv) == 0
    frames = (np.full((64, 96, 3), 40 * k, dtype=np.uint8) for k in range(5))
    save_video(frames, out / "walk.mp4", 5)
    return out


def _dom(page, profile):
    """The page's DOM after load, as headless Chromium sees it (the page's script has run)."""
    assert CHROMIUM, "chromium is missing: run scripts/bootstrap.sh --test (Debian package chromium)"
    command = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
               "--disable-background-networking", "--disable-component-update", "--disable-sync",
               f"--user-data-dir={profile}", "--virtual-time-budget=5000", "--dump-dom", page.resolve().as_uri()]
    done = subprocess.run(command, check=False, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr[-500:]
    return done.stdout


def _body(dom):
    body = re.search(r"<body([^>]*)>", dom).group(1)
    return dict(re.findall(r'data-([a-z-]+)="([^"]*)"', body))


def _cells(dom):
    return {key: html.unescape(text) for key, text in re.findall(r'data-key="([^"]+)">([^<]*)</td>', dom)}


def _matches(text, value):
    if value is None:
        return text == "—"
    if isinstance(value, bool):
        return text == str(value).lower()
    if isinstance(value, (int, float)):
        return float(text) == pytest.approx(value, rel=1e-5, abs=1e-12)
    return text == str(value)


def test_run_page_images_load_and_numbers_match(run_dir, tmp_path, capsys):
    page = tmp_path / "page.html"
    assert main(["report", str(run_dir), "--out", str(page), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["kind"] == "run" and summary["images"] == 2 and summary["videos"] == 1
    dom = _dom(page, tmp_path / "profile")
    body = _body(dom)
    assert body["images"] == "2" and body["images-broken"] == "0", body
    best = json.loads((run_dir / "best.json").read_text())
    expected = {f"metrics.{k}": v for k, v in best["metrics"].items() if k != "failure"}
    expected |= {f"validation.{k}": best["validation"].get(k) for k in best["metrics"] if k != "failure"}
    expected |= {f"parameters.{k}": v for k, v in best["parameters"].items()}
    expected |= {f"offsets.{k}": v for k, v in best["offsets"].items()}
    expected |= {f"run.{k}": v for k, v in tomllib.loads((run_dir / "run.toml").read_text()).items()}
    cells = _cells(dom)
    assert set(cells) == set(expected)
    wrong = {k: (cells[k], expected[k]) for k in expected if not _matches(cells[k], expected[k])}
    assert not wrong
    assert "data:video/mp4;base64," in dom  # the small video is embedded
    assert "CPG command" in dom


def test_fitness_plot_is_drawn_when_the_png_is_missing(run_dir, tmp_path):
    copy = tmp_path / "run"
    shutil.copytree(run_dir, copy)
    (copy / "plots" / "fitness.png").unlink()
    assert main(["report", str(copy)]) == 0
    dom = _dom(copy / "report.html", tmp_path / "profile")
    assert "from history.csv" in dom
    assert _body(dom)["images"] == "2" and _body(dom)["images-broken"] == "0"


def test_experiment_page_shows_pictures_and_tables(run_dir, tmp_path):
    experiment = tmp_path / "oscillator-selection"
    (experiment / "plots").mkdir(parents=True)
    shutil.copy(run_dir / "plots" / "fitness.png", experiment / "plots" / "curves.png")
    (experiment / "final.csv").write_text("oscillator,final_fitness\nlimit-cycle,1.8705316815620336\nsine,0.91\n")
    assert main(["report", str(experiment)]) == 0
    dom = _dom(experiment / "report.html", tmp_path / "profile")
    assert _body(dom)["images"] == "1" and _body(dom)["images-broken"] == "0"
    assert "plots/curves.png" in dom and "final.csv" in dom
    assert ">1.87053<" in dom and ">limit-cycle<" in dom


def test_a_broken_image_is_reported_by_the_page(tmp_path):
    page = report.Page("broken", ['<img src="data:image/png;base64,AAAA" alt="bad one">'], 1, 0)
    path = tmp_path / "broken.html"
    path.write_text(report.render(page))
    body = _body(_dom(path, tmp_path / "profile"))
    assert body["images-broken"] == "1" and body["images-broken-alt"] == "bad one"


def test_large_video_is_referenced_relative_to_the_page(run_dir, tmp_path, monkeypatch):
    monkeypatch.setattr(report, "EMBED_VIDEO_BYTES", 0)
    page_path = tmp_path / "pages" / "run.html"
    page_path.parent.mkdir()
    text = report.render(report.build(run_dir, page_path))
    source = re.search(r'<video[^>]* src="([^"]+)"', text).group(1)
    assert not source.startswith("data:")
    assert (page_path.parent / source).resolve() == (run_dir / "walk.mp4").resolve()


@pytest.mark.parametrize("args, words", [
    (["report", "{tmp}/missing"], "is not a directory"),
    (["report", "{tmp}/empty"], "no best.json"),
    (["report", "{run}", "--out", "{tmp}/page.txt"], "must end in .html"),
    (["report", "{run}", "--out", "{tmp}/no/dir/page.html"], "does not exist"),
    (["report", "{tmp}/corrupt"], "not valid JSON"),
])
def test_report_bad_input_exits_2_with_one_line(args, words, run_dir, tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    (tmp_path / "corrupt").mkdir()
    (tmp_path / "corrupt" / "best.json").write_text("{not json")
    argv = [a.format(tmp=tmp_path, run=run_dir) for a in args]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err
    assert not list(tmp_path.rglob("*.html")) and not (run_dir / "report.html").exists()
