"""The `gaitgen` command line: one sub-command per job, `--json` for machines, exit 2 on bad input."""

from __future__ import annotations

import argparse
import os
import sys

from gaitgen.cli import drive, evolve, gaits, nao, playback, report, robot, robustness, transfer
from gaitgen.cli.support import Parser
from gaitgen.errors import Interrupted, UsageError


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="gaitgen", description=__doc__)
    from gaitgen import __version__

    parser.add_argument("--version", action="version", version=f"gaitgen {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=Parser)
    for module in COMMANDS:
        module.add_commands(sub)
    return parser


# Every command group, in the order `gaitgen --help` lists them.
COMMANDS = (robot, gaits, evolve, playback, drive, robustness, transfer, report, nao)


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    try:
        args = build_parser().parse_args(argv)
        args.func(args)
    except UsageError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except Interrupted as stop:
        print(stop, file=sys.stderr)
        return 130
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
