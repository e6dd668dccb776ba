"""A drive schedule: when the robot gets which command, from a string or a TOML file.

    "0:forward@0.2 8:left 14:turn-left 20:stop 25:forward@0.1"

    # drive.toml, the same
    [[segment]]
    at = 0.0
    command = "forward"
    speed = 0.2          # optional, m/s along the gait's direction (rad/s for a turn)

Commands are the robot's shipped limit-cycle results of COMMAND_RESULTS (a closed-loop one with its
reflexes; on another robot than the Nao its own, `t1-frontal`; a command whose result is not
shipped is unknown) and `stop`. Everything that can be checked without simulating is checked
here (`read_schedule`), so argparse refuses a bad schedule before anything runs; the speed
ranges need the speed maps and are checked by `gaitgen.drive.run` before anything is written.
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from gaitgen.control.steer import MORPH_S, STOP, STOP_S
from gaitgen.errors import UsageError
from gaitgen.options import MAX_SECONDS, out_of_bounds
from gaitgen.results import Result, read_result, shipped_results
from gaitgen.robots import DEFAULT_ROBOT

COMMAND_RESULTS = {"forward": "frontal", "left": "lateral-left", "right": "lateral-right",
                   "turn-left": "turn-left", "turn-right": "turn-right", "forward-feedback": "frontal-feedback"}
"""Drive command -> shipped result (src/gaitgen/gaits/results/NAME.json; ROBOT-NAME.json on another robot)."""
SPEED_COMMANDS = ("forward", "left", "right", "turn-left", "turn-right")
"""The commands that take @SPEED (m/s along their gait's direction, rad/s for a turn, through a measured speed map)."""
TICK_S = 0.01  # the control tick: a segment starts on one
_TOKEN = re.compile(r"^(?P<at>[^:@\s]+):(?P<command>[A-Za-z][A-Za-z-]*)(?:@(?P<speed>[^:@\s]+))?$")


@dataclass(frozen=True)
class Segment:
    at: float  # s from the start
    command: str
    speed: float | None = None


def result_name(command: str, robot: str = DEFAULT_ROBOT) -> str:
    """The shipped result a command drives on `robot` (by the robot's name)."""
    name = COMMAND_RESULTS[command]
    return name if robot == DEFAULT_ROBOT else f"{robot}-{name}"


@lru_cache(maxsize=4)
def drive_commands(robot: str = DEFAULT_ROBOT) -> dict[str, Result]:
    """The commands available now on `robot` (by name): each of COMMAND_RESULTS whose result is
    shipped for it and of limit-cycle oscillators (what one union network can hold)."""
    shipped = shipped_results()
    out = {}
    for command in COMMAND_RESULTS:
        name = result_name(command, robot)
        if name in shipped:
            result = read_result(name)
            if result.oscillator == "limit-cycle":
                out[command] = result
    return out


def known(robot: str = DEFAULT_ROBOT) -> tuple[str, ...]:
    return (*drive_commands(robot), STOP)


def read_schedule(text: str) -> tuple[Segment, ...]:
    """A schedule from its string form or from a TOML file (a path ending in .toml, or an existing file)."""
    path = Path(text)
    if path.suffix == ".toml" or (":" not in text and path.exists()):
        try:
            data = tomllib.loads(path.read_text())
        except (OSError, UnicodeDecodeError) as error:
            raise UsageError(f"schedule file {path}: cannot read it ({error.__class__.__name__}: {error})") from None
        except tomllib.TOMLDecodeError as error:
            raise UsageError(f"schedule file {path}: not valid TOML ({error})") from None
        return parse_table(data, str(path))
    tokens = text.split()
    if not tokens:
        raise UsageError("schedule: empty (give e.g. '0:forward 8:stop')")
    segments = []
    for token in tokens:
        match = _TOKEN.match(token)
        if match is None:
            raise UsageError(f"schedule: {token!r} is not TIME:COMMAND or TIME:COMMAND@SPEED (e.g. 8:left, 0:forward@0.2)")
        at = _number(match["at"], f"schedule: {token!r}: time", MAX_SECONDS)
        speed = None if match["speed"] is None else _number(match["speed"], f"schedule: {token!r}: speed")
        segments.append(Segment(at, match["command"], speed))
    return check_segments(segments, "schedule")


def parse_table(data: dict, where: str) -> tuple[Segment, ...]:
    if set(data) - {"segment"}:
        raise UsageError(f"schedule file {where}: unknown key {sorted(set(data) - {'segment'})[0]!r} (only [[segment]])")
    rows = data.get("segment")
    if not isinstance(rows, list) or not rows:
        raise UsageError(f"schedule file {where}: needs [[segment]] tables (at = 0.0, command = \"forward\")")
    segments = []
    for k, row in enumerate(rows):
        label = f"schedule file {where}: segment[{k}]"
        extra = sorted(set(row) - {"at", "command", "speed"})
        if extra:
            raise UsageError(f"{label}: unknown key {extra[0]!r} (at, command, speed)")
        if "at" not in row or "command" not in row:
            raise UsageError(f"{label}: needs at and command")
        if not isinstance(row["command"], str):
            raise UsageError(f"{label}.command: must be a string")
        speed = row.get("speed")
        segments.append(Segment(_value(row["at"], f"{label}.at", MAX_SECONDS), row["command"],
                                None if speed is None else _value(speed, f"{label}.speed")))
    return check_segments(segments, f"schedule file {where}")


def check_segments(segments: list[Segment], where: str, robot: str = DEFAULT_ROBOT) -> tuple[Segment, ...]:
    """Known commands (on `robot`, by name), @speed only where it means something, times from 0 and increasing."""
    names = known(robot)
    for segment in segments:
        if segment.command not in names:
            missing = result_name(segment.command, robot) if segment.command in COMMAND_RESULTS else None
            why = f"; it needs the shipped result {missing}.json, not present" if missing else ""
            raise UsageError(f"{where}: unknown command {segment.command!r} at {segment.at:g} s "
                             f"(known: {', '.join(names)}{why})")
        if segment.speed is not None and segment.command not in SPEED_COMMANDS:
            takers = ", ".join(c for c in SPEED_COMMANDS if c in names)
            raise UsageError(f"{where}: {segment.command} at {segment.at:g} s takes no @speed (those that do: {takers})")
    for bad in (s for s in segments if s.at < 0):
        raise UsageError(f"{where}: time {bad.at:g} s of {bad.command} is negative")
    if segments[0].at != 0:
        raise UsageError(f"{where}: the first segment must start at 0, not {segments[0].at:g} s")
    for before, after in zip(segments, segments[1:]):
        if not after.at >= before.at + TICK_S - 1e-9:
            raise UsageError(f"{where}: times must increase (by a {TICK_S * 1000:g} ms tick at least): {after.command} "
                             f"at {after.at:g} s comes after {before.command} at {before.at:g} s")
    for k, (segment, after) in enumerate(zip(segments, segments[1:])):
        needed, what = switch_s(segments[k - 1] if k else None, segment, robot)
        if after.at - segment.at < needed - 1e-9:
            raise UsageError(f"{where}: {_label(segment)} at {segment.at:g} s lasts {after.at - segment.at:g} s, less "
                             f"than its switch takes ({needed:g} s: {what}); start {after.command} at "
                             f"{segment.at + needed:g} s or later")
    return tuple(segments)


def switch_s(before: Segment | None, segment: Segment, robot: str = DEFAULT_ROBOT) -> tuple[float, str]:
    """How long `steer.Driver`'s switch into `segment` takes after `before` (None: the start, standing),
    and what it is: a segment cut shorter would hand the next one a half-done morph, unmeasured."""
    if segment.command == STOP:
        if before is None or before.command == STOP:
            return 0.0, "none"
        return STOP_S, f"the swing out and the stand posture over {STOP_S:g} s"
    fade_in = drive_commands(robot)[segment.command].settle_s
    if before is None or before.command == STOP:
        return fade_in, f"{segment.command} fades in over its settle"
    if before.command != segment.command:
        return STOP_S + fade_in, f"a change of gait: a stop, then {segment.command} fades in"
    if before.speed == segment.speed:
        return 0.0, "none"
    return MORPH_S, "a speed change"


def _label(segment: Segment) -> str:
    return segment.command if segment.speed is None else f"{segment.command}@{segment.speed:g}"


def check_length(segments: tuple[Segment, ...], seconds: float) -> None:
    late = [s for s in segments if s.at >= seconds]
    if late:
        raise UsageError(f"schedule: {late[0].command} at {late[0].at:g} s starts at or after the end of the run "
                         f"(--seconds {seconds:g})")


def default_seconds(segments: tuple[Segment, ...]) -> float:
    """The last segment's start + 6 s, within the longest run."""
    return min(segments[-1].at + 6.0, MAX_SECONDS)


def _number(text: str, label: str, below: float | None = None) -> float:
    """A finite number (below `below`: a time, within the longest run), the rule options follow."""
    try:
        value = float(text)
    except ValueError:
        raise UsageError(f"{label} must be a number, got {text!r}") from None
    complaint = out_of_bounds(value, label, None, below, below=True)
    if complaint:
        raise UsageError(complaint)
    return value


def _value(value, label: str, below: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise UsageError(f"{label}: must be a number")
    return _number(str(value), label, below)
