"""Parse the mock autopilot's `reject` setting: a `MAV_MISSION_RESULT` or NO_ANSWER."""

from __future__ import annotations

from mission.link.messages import MissionResult
from mission.mock.server import NO_ANSWER

_SILENT_WORDS = frozenset({"NO_ANSWER", "SILENT", "NONE"})


def parse_reject(text: str) -> int:
    """`NO_SPACE`, `MAV_MISSION_DENIED`, `2`, `NO_ANSWER`... -> the code; ValueError otherwise."""
    word = text.strip().upper().removeprefix("MAV_MISSION_")
    if word in _SILENT_WORDS:
        return NO_ANSWER
    if word.isdigit() and int(word) in MissionResult._value2member_map_:
        code = int(word)
    elif word in MissionResult.__members__:
        code = int(MissionResult[word])
    else:
        known = ", ".join([*MissionResult.__members__, "NO_ANSWER"][1:])
        raise ValueError(f"reject must be one of {known} (or its number), got {text!r}")
    if code == MissionResult.ACCEPTED:
        raise ValueError("reject cannot be ACCEPTED")
    return code
