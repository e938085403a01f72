"""The mock autopilot's state file: the stored mission, in a `.waypoints` (or `.plan`) file.

Loaded at start; rewritten atomically (temporary file in the same folder, then `os.replace`)
after each accepted upload, so a reader never sees a half-written file.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Sequence
from pathlib import Path

from mission.formats.files import format_mission_text, load_mission_file, mission_format
from mission.items import MissionItem


def load_state(path: Path) -> list[MissionItem]:
    """The mission stored in `path`; empty when the file does not exist yet."""
    if not path.exists():
        return []
    return load_mission_file(path)


def save_state(path: Path, items: Sequence[MissionItem]) -> None:
    text = format_mission_text(items, mission_format(path))
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    tmp = Path(tmp_name)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        tmp.replace(path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
