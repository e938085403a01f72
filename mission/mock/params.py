"""Command and item params as the mock uses them: NaN and infinity (MAVLink's "unused", or a
hostile GCS) never crash the vehicle loop, they fall back to a default."""

from __future__ import annotations

import math

_INT32 = 2**31


def whole(value: float, default: int = 0) -> int:
    """`value` truncated to an int, or `default` when it is not a finite int32."""
    if not math.isfinite(value) or abs(value) >= _INT32:
        return default
    return int(value)


def seconds(value: float) -> float:
    """A duration: `value` when finite and positive, else 0."""
    return value if math.isfinite(value) and value > 0 else 0.0
