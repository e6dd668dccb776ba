"""`gaitgen report DIR`: one self-contained HTML page for a run or an experiment directory.

A run directory (it has best.json) gets its settings (run.toml), the fitness curves (plots/
fitness.png, or drawn from history.csv by the same function), the best gait's metrics and parameters, a plot of
CPG command against simulated joint angle for each gait joint (a short replay, made here,
the thesis' Fig. 3.5) and its videos. A `gaitgen robustness --out` directory (robustness.json) gets
the suite's section and then its tables. Any other directory is an experiment's: every PNG and
CSV table under it. Images are embedded (base64) so the page can be mailed; a video is
embedded when small and otherwise referenced relative to the page, so keep it beside it.

Every number taken from best.json sits in a cell with `data-key` (e.g. `metrics.speed_mps`) so
that a test can compare the page with the file, and an inline script records on load how many
images decoded (`data-images`, `data-images-broken` on <body>).
"""

from __future__ import annotations

import base64
import csv
import html
import json
import os
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gaitgen.checks.robustness import falls_text
from gaitgen.errors import UsageError
from gaitgen.evolve.files import fitness_figure
from gaitgen.playback.tracking import plot_tracking, track
from gaitgen.plotting import png_bytes
from gaitgen.results import read_json, read_result

JOINT_PLOT_S = 2.5  # seconds of replay after the settle in the joint plot
EMBED_VIDEO_BYTES = 4_000_000  # videos up to this size go into the page itself
CSV_ROWS = 200  # rows of a CSV table shown (the rest are counted)
_STYLE = """
body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}
h1{font-size:1.6em}h2{margin-top:1.8em;border-bottom:1px solid #ccc}
table{border-collapse:collapse;margin:.5em 0}td,th{padding:.2em .7em;border-bottom:1px solid #eee;text-align:left}
td.num{text-align:right;font-variant-numeric:tabular-nums}figure{margin:1em 0}img,video{max-width:100%}
figcaption{color:#555;font-size:.9em}.side{display:flex;gap:2em;flex-wrap:wrap}
"""
_CHECK = """
window.addEventListener("load", () => {
  const images = Array.from(document.images);
  const broken = images.filter((i) => !(i.complete && i.naturalWidth > 0));
  document.body.dataset.images = String(images.length);
  document.body.dataset.imagesBroken = String(broken.length);
  document.body.dataset.imagesBrokenAlt = broken.map((i) => i.alt).join("|");
});
"""


@dataclass(frozen=True)
class Page:
    title: str
    sections: list[str]  # HTML fragments
    images: int
    videos: int
    kind: str = "experiment"  # run, robustness (a `gaitgen robustness --out` directory) or experiment


def is_run(directory: Path) -> bool:
    return (directory / "best.json").is_file()


def build(directory: Path, page_path: Path) -> Page:
    """The page for `directory`; `page_path` is where it will be written (for relative links)."""
    return _run_page(directory, page_path) if is_run(directory) else _experiment_page(directory, page_path)


def render(page: Page) -> str:
    body = "\n".join(page.sections)
    return (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{html.escape(page.title)}</title>"
            f"<style>{_STYLE}</style><script>{_CHECK}</script></head>\n<body>\n<h1>{html.escape(page.title)}</h1>\n"
            f"{body}\n</body></html>\n")


# --- a run ------------------------------------------------------------------------------------

def _run_page(directory: Path, page_path: Path) -> Page:
    best = read_json(directory / "best.json")
    sections, images = [], 0
    settings = _read_toml(directory / "run.toml")
    if settings:
        sections.append("<h2>Settings</h2>" + _pairs_table(settings, key_prefix="run"))
    history = _read_csv(directory / "history.csv")
    fitness_png = directory / "plots" / "fitness.png"
    if fitness_png.is_file():
        sections.append("<h2>Fitness</h2>" + _figure(fitness_png.read_bytes(), "fitness per generation (plots/fitness.png)"))
        images += 1
    elif history:
        figure = fitness_figure(history, float(settings.get("episode_s", best.get("episode_s", 10.0))),
                                float(settings.get("validate_s", best.get("validation", {}).get("episode_s", 30.0))),
                                f"{best['gait'].get('name', '?')} (drawn from history.csv)")
        sections.append("<h2>Fitness</h2>" + _figure(png_bytes(figure, dpi=100), "fitness per generation (from history.csv)"))
        images += 1
    sections.append(_best_section(best))
    joints, caption = _joint_plot(directory / "best.json")
    sections.append("<h2>CPG command and joint angle</h2>" + _figure(joints, caption))
    images += 1
    if (directory / "robustness" / "robustness.json").is_file():
        sections.append(_robustness_section(directory / "robustness"))
        images += (directory / "robustness" / "push.png").is_file()
    videos = sorted(directory.glob("*.mp4"))
    if videos:
        sections.append("<h2>Video</h2>" + "".join(_video(v, page_path) for v in videos))
    title = f"gaitgen run {directory.resolve().name}: {best['gait'].get('name', '?')}, {best['oscillator']}"
    return Page(title, sections, images, len(videos), "run")


def _best_section(best: dict[str, Any]) -> str:
    metrics = best.get("metrics", {})
    validation = best.get("validation", {})
    episode, checked = best.get("episode_s"), validation.get("episode_s")
    names = [k for k in metrics if k != "failure"]
    rows = "".join(
        f"<tr><th>{html.escape(name)}</th>{_cell(metrics.get(name), f'metrics.{name}')}"
        f"{_cell(validation.get(name), f'validation.{name}')}</tr>"
        for name in names
    )
    head = (f"<tr><th>metric</th><th>episode ({_number(episode)} s)</th>"
            f"<th>validation ({_number(checked)} s)</th></tr>")
    parts = [f"<h2>Best gait (generation {html.escape(str(best.get('generation', '?')))})</h2>"]
    if holdout := best.get("holdout"):  # a run in worlds: its champion was chosen in held-out worlds
        parts.append(f"<p>Chosen in {int(holdout['worlds'])} held-out worlds: fitness "
                     f"<span data-key=\"holdout.fitness\">{_number(holdout['fitness'])}</span> there.</p>")
    parts += [f"<div class=\"side\"><div><h3>Metrics</h3><table>{head}{rows}</table></div>",
              "<div><h3>Parameters</h3>" + _pairs_table(best["parameters"], key_prefix="parameters") + "</div>"]
    if best.get("offsets"):
        parts.append("<div><h3>Joint offsets (rad)</h3>" + _pairs_table(best["offsets"], key_prefix="offsets") + "</div>")
    parts.append("</div>")
    return "".join(parts)


def _joint_plot(result_path: Path) -> tuple[bytes, str]:
    """Servo command against simulated angle for each gait joint over the settle + JOINT_PLOT_S."""
    result = read_result(result_path)
    tracking = track(result, JOINT_PLOT_S)
    fig = plot_tracking(tracking, f"{result.gait.name}: CPG command and joint angle")
    caption = (f"{JOINT_PLOT_S:g} s replay after a {tracking.settle_s:g} s settle (from t = 0): the servo command "
               "sent each 10 ms against the joint angle the simulation reached")
    if result.gait.closed_loop:  # its real commands depend on the sensors: what is drawn is the CPG alone
        caption += "; this gait has feedback: the command drawn is its CPG's open-loop output, without the feedback"
    return png_bytes(fig, dpi=100), caption


def _robustness_section(directory: Path) -> str:
    """`gaitgen robustness`'s figures (its robustness.json and push.png in `directory`): what a
    run's walk survives, beside how it walks (`gaitgen robustness DIR/best.json --out DIR/robustness`)."""
    suite = _read_suite(directory)
    try:
        summary = {"survived": f"{suite['survived']} of {suite['total']} cases ({_number(suite['seconds'])} s each)",
                   "nominal distance (m)": suite["nominal_distance_m"], "max bump (m)": suite["max_bump_m"],
                   **{f"max push {side} (N s)": value for side, value in suite["max_push_Ns"].items()},
                   **{f"max slope {side} (deg)": value for side, value in suite["max_slope_deg"].items()},
                   "friction": suite["friction_range"], "mass": suite["mass_range"],
                   "servo gain": suite["servo_gain_range"], "max delay (ms)": suite["max_delay_ms"]}
        if "max_bump_crossed_m" in suite:  # summaries of earlier releases lack the newer figures
            summary["max bump crossed (m)"] = suite["max_bump_crossed_m"]
        if "falls_to" in suite:
            summary["falls, the way the torso went"] = falls_text(suite["falls_to"])
    except (KeyError, TypeError, AttributeError) as error:
        raise UsageError(f"report: {directory / 'robustness.json'} is not a gaitgen robustness summary "
                         f"({error.__class__.__name__}: {error})") from None
    parts = ["<h2>Robustness</h2>", _pairs_table(summary, key_prefix="robustness")]
    if (directory / "push.png").is_file():
        parts.append(_figure((directory / "push.png").read_bytes(), "largest push survived at all four phases, by direction"))
    return "".join(parts)


# --- an experiment ----------------------------------------------------------------------------

def _experiment_page(directory: Path, page_path: Path) -> Page:
    pictures = sorted(p for p in directory.rglob("*.png") if p.resolve() != page_path.resolve())
    tables = sorted(directory.rglob("*.csv"))
    videos = sorted(directory.rglob("*.mp4"))
    if not (pictures or tables or videos):
        raise UsageError(f"report: {directory} holds no best.json (a run) and no PNG, CSV or MP4 files (an experiment)")
    sections, kind, title, images = [], "experiment", f"gaitgen experiment {directory.resolve().name}", 0
    if (directory / "robustness.json").is_file():  # a `gaitgen robustness --out` directory: its push plot is in the section
        suite = _read_suite(directory)
        kind, title = "robustness", f"gaitgen robustness {directory.resolve().name}: {suite.get('gait', '?')}"
        sections.append(_robustness_section(directory))
        images = int((directory / "push.png") in pictures)
        pictures = [p for p in pictures if p != directory / "push.png"]
    if pictures:
        sections.append("<h2>Figures</h2>" + "".join(
            _figure(p.read_bytes(), str(p.relative_to(directory))) for p in pictures))
    for table in tables:
        sections.append(f"<h2>{html.escape(str(table.relative_to(directory)))}</h2>" + _csv_table(table))
    if videos:
        sections.append("<h2>Videos</h2>" + "".join(_video(v, page_path) for v in videos))
    return Page(title, sections, images + len(pictures), len(videos), kind)


# --- pieces -----------------------------------------------------------------------------------

def _figure(png: bytes, caption: str) -> str:
    data = base64.b64encode(png).decode()
    alt = html.escape(caption, quote=True)
    return f"<figure><img src=\"data:image/png;base64,{data}\" alt=\"{alt}\"><figcaption>{alt}</figcaption></figure>"


def _video(path: Path, page_path: Path) -> str:
    if path.stat().st_size <= EMBED_VIDEO_BYTES:
        source = "data:video/mp4;base64," + base64.b64encode(path.read_bytes()).decode()
    else:
        source = Path(os.path.relpath(path.resolve(), page_path.resolve().parent)).as_posix()
    return (f"<figure><video controls preload=\"metadata\" src=\"{html.escape(source, quote=True)}\"></video>"
            f"<figcaption>{html.escape(path.name)}</figcaption></figure>")


def _number(value: Any) -> str:
    """A number as the page shows it: 6 significant digits (the test reads it back)."""
    if isinstance(value, bool) or value is None:
        return "—" if value is None else str(value).lower()
    if isinstance(value, (int, float)):
        return f"{value:.6g}"
    return html.escape(str(value))


def _cell(value: Any, key: str) -> str:
    kind = "num" if isinstance(value, (int, float)) and not isinstance(value, bool) else "text"
    return f"<td class=\"{kind}\" data-key=\"{html.escape(key, quote=True)}\">{_number(value)}</td>"


def _pairs_table(pairs: dict[str, Any], key_prefix: str) -> str:
    rows = "".join(f"<tr><th>{html.escape(str(k))}</th>{_cell(v, f'{key_prefix}.{k}')}</tr>" for k, v in pairs.items())
    return f"<table>{rows}</table>"


def _csv_table(path: Path) -> str:
    rows = _read_csv(path)
    if not rows:
        return "<p>(empty table)</p>"
    head = "".join(f"<th>{html.escape(k)}</th>" for k in rows[0])
    body = "".join("<tr>" + "".join(_csv_cell(v) for v in row.values()) + "</tr>" for row in rows[:CSV_ROWS])
    more = f"<p>{len(rows) - CSV_ROWS} more rows in the file.</p>" if len(rows) > CSV_ROWS else ""
    return f"<table><tr>{head}</tr>{body}</table>{more}"


def _csv_cell(text: str | None) -> str:
    try:
        return f"<td class=\"num\">{float(text):.6g}</td>"  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return f"<td>{html.escape(text or '')}</td>"


def _read_csv(path: Path) -> list[dict[str, str]]:
    if not path.is_file():
        return []
    try:
        with open(path, newline="") as handle:
            return list(csv.DictReader(handle))
    except (OSError, UnicodeDecodeError, csv.Error) as error:
        raise UsageError(f"report: cannot read {path} ({error})") from None


def _read_suite(directory: Path) -> dict[str, Any]:
    """`gaitgen robustness`'s robustness.json in `directory`."""
    path = directory / "robustness.json"
    try:
        suite = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise UsageError(f"report: cannot read {path} ({error})") from None
    if not isinstance(suite, dict):
        raise UsageError(f"report: {path} is not a gaitgen robustness summary")
    return suite


def _read_toml(path: Path) -> dict[str, Any]:
    if not path.is_file():
        return {}
    try:
        return tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise UsageError(f"report: {path} is not valid TOML ({error})") from None
