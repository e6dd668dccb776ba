"""Option types for argparse: a bad number is refused at parse time with one line naming the option.

One rule for every number a user types (every command's and experiment's options, a drive
schedule's times): it is finite and within stated bounds, its maximum included. NaN passes every
comparison and inf or 1e9 s passes `> 0`, and either runs on into a traceback, a huge allocation
or hours of work; so every number option has a maximum, given where it is declared or taken from
MAXIMA by its name (a number option with neither is a programming error, raised when the
parser is built). argparse turns the ArgumentTypeError into the parser's error, which
`gaitgen.cli` prints on one line with exit code 2, before anything runs or is written.
"""

from __future__ import annotations

import argparse
import math
from typing import Any, Callable

MAX_SECONDS = 3600.0
"""The longest run, s of simulated (or served) time: replay, race, drive, robustness, deploy, a schedule's times."""

MAXIMA: dict[str, float] = {
    "--seconds": MAX_SECONDS,
    "--episode": 600.0,  # evolve's scored episode: every candidate of every generation runs it
    "--validate": MAX_SECONDS,  # the episode each generation's best is validated on
    "--timeout": 60.0,  # s a robot may take to answer one call
    "--generations": 10_000,
    "--population": 1000,
    "--workers": 256,
    "--worlds": 64,
    "--runs": 100,
    "--budget": 7 * 24 * 60.0,  # minutes of wall time a run may train (a week)
    "--marks": 1000,
    "--envs": 4096,
    "--seed": 2**31 - 1,  # the optimisers seed numpy's RandomState (< 2**32) with seed + 2, an experiment with seed + run
}
"""The maximum of an option by its name, where its declaration gives none: the same for every command."""


def number(kind: type, name: str, low: float | None = None, high: float | None = None, *,
           above: bool = False, below: bool = False) -> Callable[[str], Any]:
    """A finite number of `kind` in [low, high] (high: MAXIMA[name] if not given); `above` / `below`
    make that end open (> low, < high)."""
    if high is None:
        if name not in MAXIMA:
            raise ValueError(f"option {name} needs a maximum: give high, or add it to gaitgen.options.MAXIMA")
        high = MAXIMA[name]

    def parse(text: str) -> Any:
        try:
            value = kind(text)
        except ValueError:
            word = "a whole number" if kind is int else "a number"
            raise argparse.ArgumentTypeError(f"{name} must be {word}, got {text!r}") from None
        complaint = out_of_bounds(value, name, low, high, above=above, below=below)
        if complaint:
            raise argparse.ArgumentTypeError(complaint)
        return value

    return parse


def positive(kind: type, name: str, high: float | None = None) -> Callable[[str], Any]:
    """A number > 0 (and <= high, or MAXIMA[name])."""
    return number(kind, name, 0, high, above=True)


def within(kind: type, name: str, low: float, high: float | None = None) -> Callable[[str], Any]:
    """A number in [low, high] (high None: MAXIMA[name])."""
    return number(kind, name, low, high)


def out_of_bounds(value: float, name: str, low: float | None, high: float | None, *,
                  above: bool = False, below: bool = False) -> str | None:
    """What is wrong with `value` as `name` (not finite: all its bounds; else the bound it breaks),
    or None: the one rule, also for numbers that are not options (a schedule's times)."""
    shown = _text(value)
    if not (isinstance(value, int) or math.isfinite(value)):  # an int of any size is finite
        bounds = _bounds(low, high, above, below)
        return f"{name} must be a finite number{' ' + bounds if bounds else ''}, got {shown}"
    if low is not None and (value <= low if above else value < low):
        return f"{name} must be {_bounds(low, None, above, below)}, got {shown}"
    if high is not None and (value >= high if below else value > high):
        return f"{name} must be {_bounds(None, high, above, below)}, got {shown}"
    return None


def inward(low: float, high: float, digits: int = 3) -> tuple[float, float]:
    """[low, high] rounded inward to `digits` decimals (more where that leaves nothing): the bounds a
    refusal prints are then themselves taken, where 0.0514 shown as 0.051 would be refused."""
    if not (math.isfinite(low) and math.isfinite(high)):  # a map without a range: nothing to round
        return low, high
    for places in range(digits, 10):
        step = 10.0**-places
        lo = round(math.ceil(round(low / step, 6)) * step, places)  # the inner round: float noise, not a step
        hi = round(math.floor(round(high / step, 6)) * step, places)
        if lo <= hi:
            return lo, hi
    return low, high


def _bounds(low, high, above: bool, below: bool) -> str:
    if low is None and high is None:
        return ""
    if high is None:
        return f"{'>' if above else '>='} {_text(low)}"
    if low is None:
        return f"{'<' if below else '<='} {_text(high)}"
    return f"in {'(' if above else '['}{_text(low)}, {_text(high)}{')' if below else ']'}"


def _text(value: float) -> str:
    """A bound or a value as typed back: whole numbers exactly (2147483647, not 2.14748e+09)."""
    return str(value) if isinstance(value, int) else f"{value:g}"
