"""JSON that strict readers (jq, browsers) take: every non-finite number written as null."""

from __future__ import annotations

import math


def finite(value: object) -> object:
    """`value` (nested dicts and lists) with every NaN and infinity as None."""
    if isinstance(value, dict):
        return {k: finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [finite(v) for v in value]
    return None if isinstance(value, float) and not math.isfinite(value) else value
