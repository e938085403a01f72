"""Errors the mission file readers raise: each names where in the file the problem is."""

from __future__ import annotations


class MissionFormatError(ValueError):
    """A mission file cannot be read (or items cannot be written in a format)."""


class WaypointsFormatError(MissionFormatError):
    """A `.waypoints` (QGC WPL 110) text is malformed; `line` is 1-based, as editors count."""

    def __init__(self, line: int, reason: str) -> None:
        super().__init__(f"line {line}: {reason}")
        self.line = line
        self.reason = reason


class PlanFormatError(MissionFormatError):
    """A `.plan` text is malformed; `where` is the JSON path (e.g. mission.items[3])."""

    def __init__(self, where: str, reason: str) -> None:
        super().__init__(f"{where}: {reason}")
        self.where = where
        self.reason = reason
