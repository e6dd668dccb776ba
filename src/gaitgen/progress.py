"""Progress of long work (a video's frames, a benchmark's runs) on stderr, never stdout.

The pattern of evolve's bar (`report.progress.GenerationBar`): a rich bar when stderr is a
terminal, otherwise a plain line every tenth of the work, so that a log shows it too and stdout
stays one JSON object with --json. One helper, low in the layers, so that `sim.render`
(every video: replay, race, drive, naoqi-sim) and `bench` use it without the CLI's help.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Iterable, Iterator
from typing import TypeVar

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

T = TypeVar("T")
PLAIN_EVERY = 100  # items between two plain lines when the total is not known


class Steps:
    """Count `total` steps of `label` (None: not known ahead) on stderr; `advance()` after each."""

    def __init__(self, label: str, total: int | None, unit: str = "") -> None:
        self.label, self.total, self.unit = label, total, unit
        self.done = 0
        self.live = sys.stderr.isatty()
        self.progress = Progress(
            TextColumn(label), MofNCompleteColumn(), BarColumn(), TextColumn(unit), TimeElapsedColumn(),
            TextColumn("left"), TimeRemainingColumn(), console=Console(stderr=True), disable=not self.live,
        )
        self.every = max(1, total // 10) if total else PLAIN_EVERY

    def __enter__(self) -> Steps:
        self.start = time.perf_counter()
        self.progress.__enter__()
        self.task = self.progress.add_task(self.label, total=self.total)
        return self

    def __exit__(self, *exc: object) -> None:
        self.progress.__exit__(*exc)
        if not self.live and exc[0] is None and self.done % self.every:  # the last count, once
            self._line()

    def advance(self, count: int = 1) -> None:
        self.done += count
        self.progress.update(self.task, completed=self.done)
        if not self.live and self.done % self.every < count:
            self._line()

    def _line(self) -> None:
        elapsed = time.perf_counter() - self.start
        of = f"/{self.total}" if self.total else ""
        left = f", ~{elapsed / self.done * (self.total - self.done):.0f} s left" if self.total and self.done else ""
        print(f"{self.label}: {self.done}{of} {self.unit}".rstrip() + f" ({elapsed:.0f} s{left})",
              file=sys.stderr, flush=True)


def counted(items: Iterable[T], label: str, total: int | None = None, unit: str = "") -> Iterator[T]:
    """`items`, counted on stderr as they are taken (total: len(items) if it has one)."""
    if total is None and hasattr(items, "__len__"):
        total = len(items)  # type: ignore[arg-type]
    with Steps(label, total, unit) as steps:
        for item in items:
            yield item
            steps.advance()
