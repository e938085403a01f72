"""Compare a mission read back from a vehicle with the one uploaded, item by item.

What the wire does to an item is taken into account: params and z travel as float32, and a frame
may come back in its `_INT` twin (PX4 reports relative-altitude items as frame 6). What the
autopilot rewrites on purpose is skipped by the caller (`skip_seqs`, e.g. ArduPilot's home at 0).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence

from mission.items import Frame, MissionItem, command_name, frame_name

# Frames that mean the same thing in their float and _INT forms.
_FRAME_TWIN: dict[int, int] = {
    Frame.GLOBAL_INT: Frame.GLOBAL,
    Frame.GLOBAL_RELATIVE_ALT_INT: Frame.GLOBAL_RELATIVE_ALT,
    Frame.GLOBAL_TERRAIN_ALT_INT: Frame.GLOBAL_TERRAIN_ALT,
}


def canonical_frame(frame: int) -> int:
    """The float-frame twin of an `_INT` frame (5 -> 0, 6 -> 3, 11 -> 10); others unchanged."""
    return int(_FRAME_TWIN.get(frame, frame))


def as_float32(value: float) -> float:
    """The value after a round trip through a MAVLink float field."""
    packed: float = struct.unpack("<f", struct.pack("<f", value))[0]
    return packed


def _same_float(a: float, b: float) -> bool:
    fa, fb = as_float32(a), as_float32(b)
    return fa == fb or (math.isnan(fa) and math.isnan(fb))


def item_differences(sent: MissionItem, got: MissionItem) -> list[str]:
    """The fields (name: sent != got) in which two items differ after the wire."""
    diffs: list[str] = []
    if canonical_frame(sent.frame) != canonical_frame(got.frame):
        diffs.append(f"frame {frame_name(sent.frame)} != {frame_name(got.frame)}")
    if sent.command != got.command:
        diffs.append(f"command {command_name(sent.command)} != {command_name(got.command)}")
    for name in ("autocontinue", "x", "y", "mission_type"):
        a, b = getattr(sent, name), getattr(got, name)
        if a != b:
            diffs.append(f"{name} {a} != {b}")
    for name in ("param1", "param2", "param3", "param4", "z"):
        a, b = getattr(sent, name), getattr(got, name)
        if not _same_float(a, b):
            diffs.append(f"{name} {a!r} != {b!r}")
    return diffs


def mission_differences(
    sent: Sequence[MissionItem], got: Sequence[MissionItem], skip_seqs: frozenset[int] = frozenset()
) -> list[str]:
    """Human-readable differences between two missions; empty when they match."""
    problems: list[str] = []
    if len(sent) != len(got):
        problems.append(f"vehicle holds {len(got)} items, {len(sent)} were sent")
    for index, (a, b) in enumerate(zip(sent, got, strict=False)):
        if index in skip_seqs:
            continue
        if b.seq != index:
            problems.append(f"seq {index}: vehicle returned seq {b.seq}")
            continue
        diffs = item_differences(a, b)
        if diffs:
            problems.append(f"seq {index}: " + ", ".join(diffs))
    return problems
