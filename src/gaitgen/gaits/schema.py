"""The gait file's schema: every table and key, checked before anything is built or written.

The structure (tables, keys, types, pairs, bounds) is a JSON Schema checked by `jsonschema`;
what a schema cannot say (joint names that must match `network.joints`, ranges inside the
robot's joint limits) is checked after it by `gaitgen.gaits.file`. Every mistake is one line
(`gaitgen.schemas`).
"""

from __future__ import annotations

from typing import Any

from gaitgen.schemas import NAMES, NUMBER, PAIR, check_schema, table

BUMP_FIELDS = ("strip", "around")  # [worlds] bump_field: a strip along the target, a disc around the start

REFLEX_SIGNALS = ("AngleX", "AngleY", "GyroscopeX", "GyroscopeY", "GyroscopeZ")  # InertialSensor names
SHARE = {"type": "number", "exclusiveMinimum": 0}  # of a distance (1: as much again)
_JOINTPAIR = {"type": "array", "items": {"type": "string"}, "minItems": 2, "maxItems": 2}

SCHEMA = table(
    {
        "name": {"type": "string", "minLength": 1},
        "description": {"type": "string"},
        "target": PAIR,
        "network": table(
            {
                "joints": {**NAMES, "minItems": 1},
                "mirror": {"type": "boolean"},
                "mirror_phase": NUMBER,
                "flip": NAMES,
                "unmirrored": NAMES,
                "alpha": {"type": "number", "exclusiveMinimum": 0},
                "connection": {"type": "array", "items": table({"joints": _JOINTPAIR}, ("joints",))},
                "cross": {"type": "array", "items": table({"joints": _JOINTPAIR, "a": NUMBER, "b": NUMBER},
                                                           ("joints",))},
            },
            ("joints",),
        ),
        "genes": table(
            {
                "tau": {**PAIR, "items": {"type": "number", "exclusiveMinimum": 0}},
                "coupling": PAIR,
                "mirror_phase": PAIR,
                "amplitude": {"type": "object", "additionalProperties": {**PAIR, "items": {"type": "number", "minimum": 0}}},
                "offset": {"type": "object", "additionalProperties": PAIR},
                "offset_follows": {"type": "object", "additionalProperties": {
                    "type": "array", "prefixItems": [{"type": "string"}, NUMBER], "minItems": 2, "maxItems": 2}},
            },
            ("tau", "amplitude", "offset"),
        ),
        "fitness": table({"heading_weight": {"type": "number", "minimum": 0}, "turn": {"enum": ["left", "right"]},
                           "drift_weight": {"type": "number", "minimum": 0}, "max_drift_share": SHARE,
                           "must_stop": {"type": "boolean"}}),
        "worlds": table({
            "count": {"type": "integer", "minimum": 1},
            "worst": {"type": "integer", "minimum": 1},
            "ramp_generations": {"type": "integer", "minimum": 1},
            "friction": {**PAIR, "items": {"type": "number", "exclusiveMinimum": 0}},
            "mass": {**PAIR, "items": {"type": "number", "exclusiveMinimum": 0}},
            "servo_gain": {**PAIR, "items": {"type": "number", "exclusiveMinimum": 0}},
            "delay_ms": {**PAIR, "items": {"type": "number", "minimum": 0}},
            "bump_height_m": {**PAIR, "items": {"type": "number", "minimum": 0}},
            "bump_field": {"enum": list(BUMP_FIELDS)},
            "bump_count": {"type": "integer", "minimum": 1},
            "slope_deg": {**PAIR, "items": {"type": "number", "minimum": 0}},
            "push_Ns": {**PAIR, "items": {"type": "number", "minimum": 0}},
        }, ("count",)),
        "sprint": table({"tau_factors": {**PAIR, "items": {"type": "number", "exclusiveMinimum": 0}},
                          "segments": {"type": "integer", "minimum": 2}}, ("tau_factors", "segments")),
        "command": table({
            "vx": PAIR, "vy": PAIR, "yaw": PAIR,
            "default": {"type": "array", "items": NUMBER, "minItems": 3, "maxItems": 3},
            "sigma": {"type": "array", "items": {"type": "number", "exclusiveMinimum": 0}, "minItems": 3, "maxItems": 3},
            "accel": {"type": "array", "items": {"type": "number", "exclusiveMinimum": 0}, "minItems": 3, "maxItems": 3},
            "segment_s": {**PAIR, "items": {"type": "number", "exclusiveMinimum": 0}},
            "idle": {"type": "number", "minimum": 0, "maximum": 1},
            "surface": {"type": "number", "minimum": 0, "maximum": 1},
            "score_after_s": {"type": "number", "minimum": 0},
            "genes": {"type": "object", "additionalProperties": {"type": "object"}},
        }, ("vx", "vy", "yaw")),
        "robot": {"type": "object", "additionalProperties": table({
            "tau": {**PAIR, "items": {"type": "number", "exclusiveMinimum": 0}},
            "amplitude": {"type": "object", "additionalProperties": {**PAIR, "items": {"type": "number", "minimum": 0}}},
            "offset": {"type": "object", "additionalProperties": PAIR},
            "heading_weight": {"type": "number", "minimum": 0},
            "max_drift_share": SHARE,
            "must_stop": {"type": "boolean"},
        })},
        "feedback": table({
            "contact": table({"gain": {**PAIR, "items": {"type": "number", "minimum": 0}}, "phase": PAIR},
                              ("gain", "phase")),
            "reflex": {"type": "array", "items": table(
                {"signal": {"enum": list(REFLEX_SIGNALS)}, "joints": {**NAMES, "minItems": 1},
                 "signs": {"type": "array", "items": {"enum": [-1, 1]}}, "gain": PAIR,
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
    check_schema(SCHEMA, data, f"gait {label}", _HINTS)
