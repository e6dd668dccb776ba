"""The run directory's own files (run.toml, history.csv, checkpoint), each written atomically;
its best.json belongs to `gaitgen.results`."""

from __future__ import annotations

import csv
import fcntl
import io
import json
import os
import pickle
import shutil
import tomllib
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from gaitgen import __version__
from gaitgen.errors import UsageError
from gaitgen.plotting import pyplot
from gaitgen.storage import atomic_write

CHECKPOINT_FORMAT = 1
LOCK_NAME = "lock"


@contextmanager
def run_lock(out: Path) -> Iterator[None]:
    """Own the run directory `out` for the block: an exclusive OS lock (flock) on out/lock.

    A second process is refused at once, and the lock goes with the process whatever way it
    ends (even SIGKILL). A directory this call created is removed again if the block fails
    before writing anything into it.
    """
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
        handle = open(out / LOCK_NAME, "a+")
    except OSError as error:
        raise UsageError(f"cannot create output directory {out}: {error.strerror}") from None
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        handle.seek(0)
        owner = handle.read().strip() or "?"
        handle.close()
        raise UsageError(f"{out} is in use by another gaitgen process (pid {owner}); wait for it or choose another --out")
    handle.seek(0)
    handle.truncate()
    handle.write(f"{os.getpid()}\n")
    handle.flush()
    try:
        yield
    except BaseException:
        if created and all(p.name in (LOCK_NAME, "plots") for p in out.iterdir()) and not any((out / "plots").glob("*")):
            shutil.rmtree(out, ignore_errors=True)
        raise
    finally:
        handle.close()


def read_run_toml(out: Path) -> dict[str, Any]:
    """The resolved configuration a run wrote (run.toml)."""
    path = out / "run.toml"
    if not path.is_file():
        raise UsageError(f"no run to resume in {out}: {path} not found")
    try:
        return tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise UsageError(f"{path} is not valid TOML ({error})") from None


def write_toml(path: Path, table: dict[str, Any]) -> None:
    """Flat tables of str/int/float/bool values (enough for run.toml; JSON strings are TOML strings)."""
    lines = [f"# gaitgen {__version__}: the resolved configuration of this run"]
    for key, value in table.items():
        if value is None:
            continue
        lines.append(f"{key} = {json.dumps(value) if not isinstance(value, bool) else str(value).lower()}")
    atomic_write(path, ("\n".join(lines) + "\n").encode())


def write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    """Rows as CSV, the columns of every row in order of appearance (a run resumed from an older
    version's checkpoint has rows without the newer columns: those cells are empty)."""
    buffer = io.StringIO()
    if rows:
        writer = csv.DictWriter(buffer, fieldnames=list(dict.fromkeys(key for row in rows for key in row)))
        writer.writeheader()
        writer.writerows(rows)
    atomic_write(path, buffer.getvalue().encode())


def write_checkpoint(path: Path, state: dict[str, Any]) -> None:
    atomic_write(path, pickle.dumps({"format": CHECKPOINT_FORMAT, "version": __version__, **state}))


def read_checkpoint(path: Path) -> dict[str, Any]:
    if not path.is_file():
        raise UsageError(f"no checkpoint to resume from: {path} not found")
    try:
        state = pickle.loads(path.read_bytes())
    except Exception:  # a truncated or foreign file: pickle raises many kinds
        raise UsageError(f"checkpoint {path} is corrupt (cannot be read)") from None
    if not isinstance(state, dict) or state.get("format") != CHECKPOINT_FORMAT:
        raise UsageError(f"checkpoint {path} is not a gaitgen checkpoint of format {CHECKPOINT_FORMAT}")
    return state


def fitness_figure(history: list[dict[str, Any]], episode_s: float, validate_s: float, title: str):
    """plots/fitness.png: fitness per second of episode, so that the training and the validation
    curves (10 s and 30 s episodes by default) share one axis; whole generations on the x axis."""
    from matplotlib.ticker import MaxNLocator


    plt = pyplot()
    generations = [int(h["generation"]) for h in history]
    per_s = lambda key, seconds: [float(h[key]) / seconds for h in history]  # noqa: E731
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(generations, per_s("best", episode_s), label=f"best of the generation ({episode_s:g} s episode)")
    ax.plot(generations, per_s("mean", episode_s), label="mean of the generation")
    ax.plot(generations, per_s("best_validated", validate_s), label=f"best validated so far ({validate_s:g} s episode)")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("generation")
    ax.set_ylabel("fitness per second of episode (m/s)")
    ax.set_title(title)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig
