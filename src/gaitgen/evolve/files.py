"""The run directory's files (each written atomically, see gaitgen.storage) and their readers."""

from __future__ import annotations

import csv
import io
import json
import pickle
from pathlib import Path
from typing import Any

from gaitgen import __version__
from gaitgen.errors import UsageError
from gaitgen.storage import atomic_write

RESULT_FORMAT = 1
CHECKPOINT_FORMAT = 1


def write_json(path: Path, value: Any) -> None:
    atomic_write(path, (json.dumps(value, indent=2) + "\n").encode())


def write_toml(path: Path, table: dict[str, Any]) -> None:
    """Flat tables of str/int/float/bool values (enough for run.toml; JSON strings are TOML strings)."""
    lines = [f"# gaitgen {__version__}: the resolved configuration of this run"]
    for key, value in table.items():
        if value is None:
            continue
        lines.append(f"{key} = {json.dumps(value) if not isinstance(value, bool) else str(value).lower()}")
    atomic_write(path, ("\n".join(lines) + "\n").encode())


def write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    buffer = io.StringIO()
    if rows:
        writer = csv.DictWriter(buffer, fieldnames=list(rows[0]))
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


def read_result(path: Path) -> dict[str, Any]:
    """A best.json, checked: readable, of this format, with the fields a replay needs."""
    if not path.is_file():
        raise UsageError(f"result file {path} not found")
    try:
        result = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise UsageError(f"result file {path} is not valid JSON ({error})") from None
    if not isinstance(result, dict) or result.get("format") != RESULT_FORMAT:
        raise UsageError(f"result file {path} is not a gaitgen result of format {RESULT_FORMAT}")
    for field in ("gait", "oscillator", "parameters"):
        if field not in result:
            raise UsageError(f"result file {path} lacks the field {field!r}")
    return result
