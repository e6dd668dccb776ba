"""Commands that look back on runs: report, experiment."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from gaitgen.cli.support import Parser, command, emit, print_pairs
from gaitgen.errors import UsageError


def cmd_report(args: argparse.Namespace) -> None:
    from gaitgen.report.html import build, render
    from gaitgen.storage import atomic_write, writable

    directory = Path(args.directory)
    if not directory.is_dir():
        raise UsageError(f"report: {directory} is not a directory")
    out = writable(Path(args.out) if args.out else directory / "report.html")
    if out.suffix.lower() not in (".html", ".htm"):
        raise UsageError(f"--out must end in .html, got {args.out}")
    page = build(directory, out)
    text = render(page)
    atomic_write(out, text.encode())
    summary = {"page": str(out), "kind": page.kind, "title": page.title,
               "images": page.images, "videos": page.videos, "bytes": len(text.encode())}

    def human(s: dict[str, Any]) -> None:
        print(f"wrote {s['page']} ({s['kind']}: {_count(s['images'], 'image')}, {_count(s['videos'], 'video')}, "
              f"{s['bytes'] / 1e6:.2f} MB)")

    emit(summary, args.json, human)


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}{'' if n == 1 else 's'}"


def _add_report(sub: argparse._SubParsersAction) -> None:
    parser = command(sub, "report", "one self-contained HTML page for a run, robustness or experiment directory", cmd_report)
    parser.add_argument("directory", metavar="DIR", help="a run directory (with best.json), a `gaitgen robustness` one (robustness.json) "
                        "or an experiment's")
    parser.add_argument("--out", metavar="PAGE.html", help="the page to write (default DIR/report.html)")


def cmd_experiment(args: argparse.Namespace) -> None:
    from gaitgen.experiments import registry

    experiment = registry()[args.name]
    out = Path(args.out or Path("runs") / "experiments" / args.name)
    created = [p for p in (out, *out.parents) if not p.exists()]
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise UsageError(f"cannot create output directory {out}: {error.strerror}") from None
    try:
        summary = experiment.run(args, out)
    except UsageError:  # a bad option found by the experiment: leave no empty directory behind
        for path in created:
            if path.is_dir() and not any(path.iterdir()):
                path.rmdir()
        raise
    summary.setdefault("out", str(out))
    emit(summary, args.json, print_pairs)


def _add_experiment(sub: argparse._SubParsersAction) -> None:
    from gaitgen.experiments import registry

    parser = sub.add_parser("experiment", help="run one of the thesis' experiments")
    names = parser.add_subparsers(dest="name", required=True, metavar="NAME", parser_class=Parser)
    for name, experiment in registry().items():
        one = command(names, name, experiment.help, cmd_experiment, json_help="print the summary as one JSON object")
        one.add_argument("--out", help="directory for the plot and CSV (default runs/experiments/NAME)")
        experiment.add_arguments(one)


def add_commands(sub: argparse._SubParsersAction) -> None:
    for add in (_add_report, _add_experiment):
        add(sub)
