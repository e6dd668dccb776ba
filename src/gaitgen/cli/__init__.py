"""The `gaitgen` command line: one sub-command per job, `--json` for machines, exit 2 on bad input."""

from __future__ import annotations

import argparse
import os
import select
import sys

from gaitgen.cli import drive, evolve, gaits, model, naoqi, playback, rcss, report, robustness, train, transfer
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
COMMANDS = (model, gaits, evolve, train, playback, drive, robustness, transfer, report, naoqi, rcss)


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    try:
        args = build_parser().parse_args(argv)
        args.func(args)
        sys.stdout.flush()  # a closed pipe shows here, not in the interpreter's exit
    except BrokenPipeError:
        if not _stdout_gone():  # another pipe broke (ffmpeg's, writing a video): a real failure
            raise
        _quiet_stdout()
        return 1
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


def _stdout_gone() -> bool:
    """Whether stdout's reader has closed it (POLLERR on its pipe)."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # no file behind stdout (a test's capture): not its pipe
        return False
    if not hasattr(select, "poll"):  # Windows: take it as stdout's
        return True
    poller = select.poll()
    poller.register(fd, select.POLLOUT)
    return any(event & select.POLLERR for _, event in poller.poll(0))


def _quiet_stdout() -> None:
    """The reader went away (`gaitgen ... | head -1`): the rest of stdout goes to devnull, so that
    the interpreter's own flush at exit raises no second BrokenPipeError (the Python docs' way)."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())


if __name__ == "__main__":
    sys.exit(main())
