"""JSON that strict readers (jq, browsers) take: every non-finite number written as null."""

from __future__ import annotations

import json
import math


def finite(value: object) -> object:
    """`value` (nested dicts and lists) with every NaN and infinity as None."""
    if isinstance(value, dict):
        return {k: finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [finite(v) for v in value]
    return None if isinstance(value, float) and not math.isfinite(value) else value


def emit_json(value: object) -> None:
    """Print `value` as one line of strict JSON (every NaN and infinity as null): what every command's `--json`
    prints."""
    print(json.dumps(finite(value), allow_nan=False))
