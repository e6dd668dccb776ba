"""The gait file's schema: every table and key, checked before anything is built or written.

The structure (tables, keys, types, pairs, bounds) is a JSON Schema checked by `jsonschema`;
what a schema cannot say (joint names that must match `network.joints`, ranges inside the
robot's joint limits) is checked after it by `gaitgen.gaits.file`. Every mistake is one line:
the file, the key's path, what is wrong and, for an unknown key, the nearest valid name.
"""

from __future__ import annotations

import difflib
from typing import Any

from gaitgen.errors import UsageError

REFLEX_SIGNALS = ("AngleX", "AngleY", "GyroscopeX", "GyroscopeY", "GyroscopeZ")  # InertialSensor names
_NUMBER = {"type": "number"}
_PAIR = {"type": "array", "items": _NUMBER, "minItems": 2, "maxItems": 2}
_NAMES = {"type": "array", "items": {"type": "string"}}
_JOINT_PAIR = {"type": "array", "items": {"type": "string"}, "minItems": 2, "maxItems": 2}


def _table(properties: dict[str, Any], required: tuple[str, ...] = (), **extra: Any) -> dict[str, Any]:
    return {"type": "object", "properties": properties, "required": list(required), "additionalProperties": False,
            **extra}


SCHEMA = _table(
    {
        "name": {"type": "string", "minLength": 1},
        "description": {"type": "string"},
        "target": _PAIR,
        "network": _table(
            {
                "joints": {**_NAMES, "minItems": 1},
                "mirror": {"type": "boolean"},
                "mirror_phase": _NUMBER,
                "flip": _NAMES,
                "unmirrored": _NAMES,
                "alpha": {"type": "number", "exclusiveMinimum": 0},
                "connection": {"type": "array", "items": _table({"joints": _JOINT_PAIR}, ("joints",))},
                "cross": {"type": "array", "items": _table({"joints": _JOINT_PAIR, "a": _NUMBER, "b": _NUMBER},
                                                           ("joints",))},
            },
            ("joints",),
        ),
        "genes": _table(
            {
                "tau": {**_PAIR, "items": {"type": "number", "exclusiveMinimum": 0}},
                "coupling": _PAIR,
                "mirror_phase": _PAIR,
                "amplitude": {"type": "object", "additionalProperties": {**_PAIR, "items": {"type": "number", "minimum": 0}}},
                "offset": {"type": "object", "additionalProperties": _PAIR},
                "offset_follows": {"type": "object", "additionalProperties": {
                    "type": "array", "prefixItems": [{"type": "string"}, _NUMBER], "minItems": 2, "maxItems": 2}},
            },
            ("tau", "amplitude", "offset"),
        ),
        "fitness": _table({"heading_weight": {"type": "number", "minimum": 0}, "turn": {"enum": ["left", "right"]},
                           "drift_weight": {"type": "number", "minimum": 0}}),
        "worlds": _table({
            "count": {"type": "integer", "minimum": 1},
            "worst": {"type": "integer", "minimum": 1},
            "friction": {**_PAIR, "items": {"type": "number", "exclusiveMinimum": 0}},
            "mass": {**_PAIR, "items": {"type": "number", "exclusiveMinimum": 0}},
            "servo_gain": {**_PAIR, "items": {"type": "number", "exclusiveMinimum": 0}},
            "delay_ms": {**_PAIR, "items": {"type": "number", "minimum": 0}},
            "bump_height_m": {**_PAIR, "items": {"type": "number", "minimum": 0}},
            "slope_deg": {**_PAIR, "items": {"type": "number", "minimum": 0}},
            "push_Ns": {**_PAIR, "items": {"type": "number", "minimum": 0}},
        }, ("count",)),
        "sprint": _table({"tau_factors": {**_PAIR, "items": {"type": "number", "exclusiveMinimum": 0}},
                          "segments": {"type": "integer", "minimum": 2}}, ("tau_factors", "segments")),
        "command": _table({
            "vx": _PAIR, "vy": _PAIR, "yaw": _PAIR,
            "default": {"type": "array", "items": _NUMBER, "minItems": 3, "maxItems": 3},
            "sigma": {"type": "array", "items": {"type": "number", "exclusiveMinimum": 0}, "minItems": 3, "maxItems": 3},
            "accel": {"type": "array", "items": {"type": "number", "exclusiveMinimum": 0}, "minItems": 3, "maxItems": 3},
            "segment_s": {**_PAIR, "items": {"type": "number", "exclusiveMinimum": 0}},
            "idle": {"type": "number", "minimum": 0, "maximum": 1},
            "genes": {"type": "object", "additionalProperties": {"type": "object"}},
        }, ("vx", "vy", "yaw")),
        "feedback": _table({
            "contact": _table({"gain": {**_PAIR, "items": {"type": "number", "minimum": 0}}, "phase": _PAIR},
                              ("gain", "phase")),
            "reflex": {"type": "array", "items": _table(
                {"signal": {"enum": list(REFLEX_SIGNALS)}, "joints": {**_NAMES, "minItems": 1},
                 "signs": {"type": "array", "items": {"enum": [-1, 1]}}, "gain": _PAIR,
                 "filter_s": {"type": "number", "minimum": 0}},
                ("signal", "joints", "gain"))},
        }),
    },
    ("name", "network", "genes"),
)

# what each key means, in the words of the README's schema table (and of `gaitgen gaits show`)
_HINTS = {
    ("network", "connection"): "in-leg connection weights are genes; fixed weights go on a [[network.cross]]",
}


def check(data: dict[str, Any], label: str) -> None:
    """Refuse the first mistake in a parsed gait file with one line naming its key."""
    from jsonschema import Draft202012Validator

    errors = sorted(Draft202012Validator(SCHEMA).iter_errors(data), key=lambda e: (len(e.absolute_path), list(map(str, e.absolute_path))))
    if errors:
        raise UsageError(f"gait {label}: {_describe(errors[0])}")


def key_path(parts) -> str:
    """network.connection[1].joints from ("network", "connection", 1, "joints")."""
    out = ""
    for part in parts:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _describe(error) -> str:
    path = list(error.absolute_path)
    where = key_path(path) or "the file"
    if error.validator == "additionalProperties":
        allowed = list(error.schema.get("properties", {}))
        unknown = sorted(set(error.instance) - set(allowed))[0]
        near = difflib.get_close_matches(unknown, allowed, n=1)
        hint = f" (did you mean {near[0]}?)" if near else f" (valid: {', '.join(allowed)})"
        table = tuple(p for p in path if not isinstance(p, int))
        if table in _HINTS:
            hint += f"; {_HINTS[table]}"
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


_TYPE_WORDS = {"integer": "whole number", "number": "number", "string": "string", "boolean": "boolean (true or false)", "array": "list",
               "object": "table"}
