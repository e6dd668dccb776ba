"""`gaitgen gaits list | show NAME | check FILE`: the shipped gaits, one to copy from, and a user's file checked."""

from __future__ import annotations

import argparse
from typing import Any

from gaitgen.cli.support import Parser, command, emit, robot_of
from gaitgen.errors import UsageError


def cmd_list(args: argparse.Namespace) -> None:
    from gaitgen.gaits import Genome, available, load_gait
    robot = robot_of(args)
    rows = []
    for name in available():
        gait = load_gait(name, robot)
        rows.append({"name": name, "description": gait.description, "joints": list(gait.joints),
                     "target": list(gait.target), "genes": Genome.of(gait, "limit-cycle").size})

    def human(s: dict[str, Any]) -> None:
        width = max(len(r["name"]) for r in s["gaits"])
        for r in s["gaits"]:
            print(f"{r['name']:<{width}}  {len(r['joints'])} joints, {r['genes']} genes (limit cycle)  {r['description']}")
        print("show one with: gaitgen gaits show NAME > my-gait.toml")

    emit({"gaits": rows}, args.json, human)


def cmd_show(args: argparse.Namespace) -> None:
    from gaitgen.gaits.file import shipped_text

    print(shipped_text(args.name), end="")


def cmd_check(args: argparse.Namespace) -> None:
    from gaitgen.gaits import OSCILLATORS, Genome, load_gait
    gait = load_gait(args.file, robot_of(args))
    genes, unsupported = {}, {}
    for kind in OSCILLATORS:  # each model builds, or says why it cannot
        try:
            genes[kind] = Genome.of(gait, kind).size
        except UsageError as error:
            unsupported[kind] = str(error)
    if not genes:
        raise UsageError(next(iter(unsupported.values())))
    summary = {"file": args.file, "name": gait.name, "joints": list(gait.joints), "genes": genes,
               "closed_loop": gait.closed_loop, "unsupported": unsupported}

    def human(s: dict[str, Any]) -> None:
        counts = ", ".join(f"{n} {kind}" for kind, n in s["genes"].items())
        loop = "closed loop (feedback)" if s["closed_loop"] else "open loop"
        print(f"{s['file']}: gait {s['name']} is valid, {loop}: {len(s['joints'])} joints ({', '.join(s['joints'])}); "
              f"genes: {counts}")
        for kind, why in s["unsupported"].items():
            print(f"  not with --oscillator {kind}: {why}")

    emit(summary, args.json, human)


def add_commands(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("gaits", help="the shipped gaits: list them, show one to copy from, check your own file")
    verbs = parser.add_subparsers(dest="verb", required=True, metavar="VERB", parser_class=Parser)
    command(verbs, "list", "the shipped gaits", cmd_list)
    show = command(verbs, "show", "print a shipped gait file (to copy from)", cmd_show, json_help=None)
    show.add_argument("name", metavar="NAME")
    check = command(verbs, "check", "check a gait file against the schema and the robot", cmd_check)
    check.add_argument("file", metavar="FILE.toml")
