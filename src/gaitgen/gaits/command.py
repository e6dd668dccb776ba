"""A command gait's `[command]` table: the velocity box the walk engine accepts, how its episodes
change the command, and the genes that make its swing and posture depend on the command.

    [command]
    vx = [-0.10, 0.30]          # m/s forward (the box; every command in its inscribed ellipsoid walks)
    vy = [-0.15, 0.15]          # m/s to the left
    yaw = [-1.0, 1.0]           # rad/s counter-clockwise
    [command.genes]             # <joint>.<part>.<term> = gene range: part offset | sin | cos | lift,
    LHipPitch.sin.vx = [0, 1.5] # term base | vx | vy | yaw | abs_vx | abs_vy | abs_yaw; tau.<term>

A schedule is a tuple of segments (start_s, vx, vy, yaw) from t = 0 of an episode; each holds until
the next, the last to the end. Training schedules are drawn from (seed, generation) like the
worlds; the validation schedule from a fixed key, so every replay of a result sees the same one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from gaitgen.cpg.commanded import FEATURES
from gaitgen.errors import UsageError

AXES = ("vx", "vy", "yaw")
UNITS = ("m/s", "m/s", "rad/s")
PARTS = ("offset", "sin", "cos", "lift")  # lift: a half wave in the swing (`cpg.commanded`)
VALIDATION_KEY = 20  # the validation schedule's generator seed: one schedule for every result of a gait

Schedule = tuple[tuple[float, float, float, float], ...]


@dataclass(frozen=True)
class CommandBox:
    """The commands a walk engine takes and how it is trained on them."""

    low: tuple[float, float, float]
    high: tuple[float, float, float]
    default: tuple[float, float, float] = (0.2, 0.0, 0.0)  # replay's and robustness' command
    sigma: tuple[float, float, float] = (0.15, 0.15, 0.6)  # tracking fitness width per axis
    segment_s: tuple[float, float] = (2.0, 4.0)  # a training segment's length
    idle: float = 0.1  # share of training segments that command a stop
    surface: float = 0.0  # share of the others drawn on the ellipsoid's surface: the box's edges
    score_after_s: float = 1.0  # the tracking fitness scores each segment from this long after its change
    accel: tuple[float, float, float] = (0.5, 0.3, 2.0)  # the engine's command slew, per s
    terms: tuple[tuple[str, str, str, tuple[float, float]], ...] = ()  # (joint | "tau", part, term, range)

    @property
    def centre(self) -> np.ndarray:
        return 0.5 * (np.asarray(self.low) + np.asarray(self.high))

    @property
    def semi(self) -> np.ndarray:
        return 0.5 * (np.asarray(self.high) - np.asarray(self.low))

    def check(self, command, what: str = "command") -> np.ndarray:
        """A command (3,) as floats, or a one-line UsageError: not 3 numbers, not finite, outside the box."""
        try:
            c = np.asarray(command, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise UsageError(f"{what}: must be 3 numbers (vx, vy, yaw), got {command!r}") from None
        if c.shape != (3,):
            raise UsageError(f"{what}: must be 3 numbers (vx, vy, yaw), got {c.size}")
        if not np.all(np.isfinite(c)):
            raise UsageError(f"{what}: must be finite numbers, got {', '.join(f'{v:g}' for v in c)}")
        for axis, value, low, high, unit in zip(AXES, c, self.low, self.high, UNITS):
            if not low - 1e-9 <= value <= high + 1e-9:
                raise UsageError(f"{what}: {axis} {value:g} {unit} is outside the engine's box [{low:g}, {high:g}]")
        return c

    def ellipsoid(self, command) -> float:
        """|(c - centre) / semi|: <= 1 inside the box's inscribed ellipsoid (what the engine was trained on)."""
        return float(np.linalg.norm((np.asarray(command, dtype=float) - self.centre) / self.semi))

    def limit(self, command) -> np.ndarray:
        """The command scaled toward standing (0, 0, 0) onto the ellipsoid if it lies outside it
        (direction kept, as ALMotion clips a move to its caps); inside, unchanged."""
        c = np.asarray(command, dtype=float)
        if self.ellipsoid(c) <= 1.0:
            return c
        a, b = c / self.semi, self.centre / self.semi
        ab, aa = float(a @ b), float(a @ a)
        scale = (ab + np.sqrt(max(ab * ab - aa * (float(b @ b) - 1.0), 0.0))) / aa
        return c * min(max(scale, 0.0), 1.0)

    def normalised(self, command) -> np.ndarray:
        """moveToward's -1..1 per axis to a velocity: +1 the box's high end, -1 its low end."""
        u = np.asarray(command, dtype=float)
        return np.where(u >= 0, u * np.asarray(self.high), -u * np.asarray(self.low))

    def draw(self, rng: np.random.Generator) -> np.ndarray:
        """A command uniform in the inscribed ellipsoid (or a stop, with probability `idle`; on its
        surface with probability `surface`, where uniform draws rarely go and an engine trained on
        them alone saturates). No draw for `surface` when it is 0: older schedules stay the same."""
        if rng.random() < self.idle:
            return np.zeros(3)
        on_surface = self.surface > 0 and rng.random() < self.surface
        direction = rng.normal(size=3)
        u = direction / np.linalg.norm(direction) * (1.0 if on_surface else rng.random() ** (1 / 3))
        return self.centre + self.semi * u

    def schedule(self, seconds: float, rng: np.random.Generator, first: np.ndarray | None = None) -> Schedule:
        """Segments of `segment_s` lengths covering `seconds`, each a drawn command (`first` for the first)."""
        segments, t = [], 0.0
        while t < seconds:
            c = np.asarray(first, dtype=float) if first is not None and not segments else self.draw(rng)
            segments.append((round(t, 6), *(round(float(v), 6) for v in c)))
            t += float(rng.uniform(*self.segment_s))
        return tuple(segments)

    def validation(self, seconds: float) -> Schedule:
        """The schedule every validation, champion check and replay of this gait runs (a fixed key)."""
        return self.schedule(seconds, np.random.default_rng(VALIDATION_KEY))


def command_at(schedule: Schedule, times: np.ndarray) -> np.ndarray:
    """The command (len(times), 3) a schedule holds at each time."""
    starts = np.array([s[0] for s in schedule])
    values = np.array([s[1:] for s in schedule], dtype=float)
    return values[np.clip(np.searchsorted(starts, times, side="right") - 1, 0, len(schedule) - 1)]


def parse_command(table: dict[str, Any] | None, side_joints: tuple[str, ...], where: str) -> CommandBox | None:
    """The `[command]` table (already checked by the schema) as a CommandBox; its genes name side joints."""
    if table is None:
        return None
    low, high = [], []
    for axis in AXES:
        a, b = (float(v) for v in table[axis])
        if not a <= 0.0 <= b or a == b:
            raise UsageError(f"{where}command.{axis}: the box must contain 0 (standing) and not be empty, got [{a:g}, {b:g}]")
        low.append(a)
        high.append(b)
    terms = []
    for joint, parts in table.get("genes", {}).items():
        if joint != "tau" and joint not in side_joints:
            raise UsageError(f"{where}command.genes.{joint}: not a joint of network.joints (or tau)")
        for part, by_term in (parts.items() if joint != "tau" else [("tau", parts)]):
            if joint != "tau" and part not in PARTS:
                raise UsageError(f"{where}command.genes.{joint}.{part}: unknown part (valid: {', '.join(PARTS)})")
            if not isinstance(by_term, dict):
                raise UsageError(f"{where}command.genes.{joint}.{part}: must be a table of terms (e.g. {part}.vx = [lo, hi])")
            for term, value in by_term.items():
                if term not in FEATURES or (part in ("offset", "sin", "tau") and term == "base"):
                    valid = [f for f in FEATURES if f != "base" or part in ("cos", "lift")]
                    raise UsageError(f"{where}command.genes.{joint}.{part}.{term}: unknown term (valid: {', '.join(valid)})")
                lo, hi = float(value[0]), float(value[1])
                if not lo < hi:
                    raise UsageError(f"{where}command.genes.{joint}.{part}.{term}: range is empty or inverted")
                terms.append((joint, part, term, (lo, hi)))
    box = CommandBox(tuple(low), tuple(high), terms=tuple(terms),
                     **{k: tuple(float(v) for v in table[k]) for k in ("default", "sigma", "segment_s", "accel") if k in table},
                     **{k: float(table[k]) for k in ("idle", "surface", "score_after_s") if k in table})
    box.check(box.default, f"{where}command.default")
    return box
