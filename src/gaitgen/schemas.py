"""JSON-Schema checks of gaitgen's TOML files (gait files, robot role maps), one line per mistake.

`jsonschema` checks the structure (tables, keys, types, pairs, bounds); this module turns its
first error into one line naming the file, the key's path, what is wrong and, for an unknown
key, the nearest valid name. What a schema cannot say is checked by each file's own reader.
"""

from __future__ import annotations

import difflib
from typing import Any

from gaitgen.errors import UsageError

NUMBER = {"type": "number"}
PAIR = {"type": "array", "items": NUMBER, "minItems": 2, "maxItems": 2}
NAMES = {"type": "array", "items": {"type": "string"}}


def table(properties: dict[str, Any], required: tuple[str, ...] = (), **extra: Any) -> dict[str, Any]:
    """A TOML table with exactly these keys (`required` among them)."""
    return {"type": "object", "properties": properties, "required": list(required), "additionalProperties": False,
            **extra}


def check_schema(schema: dict[str, Any], data: dict[str, Any], label: str,
                 hints: dict[tuple[str, ...], str] | None = None) -> None:
    """Refuse the first mistake in `data` (the shallowest first) with one line: "{label}: {key}: {what}"."""
    from jsonschema import Draft202012Validator

    errors = sorted(Draft202012Validator(schema).iter_errors(data),
                    key=lambda e: (len(e.absolute_path), list(map(str, e.absolute_path))))
    if errors:
        raise UsageError(f"{label}: {_describe(errors[0], hints or {})}")


def did_you_mean(name: str, valid) -> str:
    """" (did you mean X?)" for the nearest of `valid` to a mistyped `name`, or "" if none is near."""
    near = difflib.get_close_matches(name, list(valid), n=1)
    return f" (did you mean {near[0]}?)" if near else ""


def key_path(parts) -> str:
    """network.connection[1].joints from ("network", "connection", 1, "joints")."""
    out = ""
    for part in parts:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _describe(error, hints: dict[tuple[str, ...], str]) -> str:
    path = list(error.absolute_path)
    where = key_path(path) or "the file"
    if error.validator == "additionalProperties":
        allowed = list(error.schema.get("properties", {}))
        unknown = sorted(set(error.instance) - set(allowed))[0]
        hint = did_you_mean(unknown, allowed) or f" (valid: {', '.join(allowed)})"
        named = tuple(p for p in path if not isinstance(p, int))
        if named in hints:
            hint += f"; {hints[named]}"
        return f"{key_path([*path, unknown])}: unknown key{hint}"
    if error.validator == "required":
        missing = [k for k in error.validator_value if k not in error.instance][0]
        return f"{key_path([*path, missing])}: missing (required)"
    if error.validator == "type":
        return f"{where}: must be a {_TYPE_WORDS.get(error.validator_value, error.validator_value)}, got {error.instance!r}"
    if error.validator in ("minItems", "maxItems") and error.schema.get("minItems") == error.schema.get("maxItems") == 2:
        return f"{where}: must be a pair [a, b], got {error.instance!r}"
    if error.validator == "minimum":
        return f"{where}: must be >= {error.validator_value}, got {error.instance!r}"
    if error.validator == "exclusiveMinimum":
        return f"{where}: must be > {error.validator_value}, got {error.instance!r}"
    if error.validator == "minLength":
        return f"{where}: must not be empty"
    if error.validator == "enum":
        return f"{where}: must be one of {', '.join(map(str, error.validator_value))}, got {error.instance!r}"
    if error.validator == "minItems":
        return f"{where}: must list at least {error.validator_value}"
    return f"{where}: {error.message}"


_TYPE_WORDS = {"integer": "whole number", "number": "number", "string": "string", "boolean": "boolean (true or false)",
               "array": "list", "object": "table"}
