"""Render `mission/mavlink_names.py` from pymavlink's ArduPilot dialect (a superset of common).

Run `.venv/bin/python -m tests.mission.render_mavlink_names > mission/mavlink_names.py` after a
pymavlink upgrade; `test_mavlink_names.py` fails while the table and pymavlink disagree.
"""

from __future__ import annotations

from importlib.metadata import version
from typing import Any

RESERVED = "RESERVED"


def dialect_enums() -> tuple[dict[int, Any], dict[int, Any]]:
    from pymavlink.dialects.v20 import ardupilotmega

    def entries(name: str) -> dict[int, Any]:
        return {
            value: entry
            for value, entry in ardupilotmega.enums[name].items()
            if not entry.name.endswith("_ENUM_END") and RESERVED not in entry.name
        }

    return entries("MAV_CMD"), entries("MAV_FRAME")


def expected_tables() -> tuple[dict[int, str], dict[int, str], frozenset[int]]:
    """(command names, frame names, commands whose params 5/6 are a latitude/longitude)."""
    commands, frames = dialect_enums()
    command_names = {value: e.name.removeprefix("MAV_CMD_") for value, e in commands.items()}
    frame_names = {value: e.name.removeprefix("MAV_FRAME_") for value, e in frames.items()}
    positioned = frozenset(value for value, e in commands.items() if e.has_location)
    return command_names, frame_names, positioned


def render() -> str:
    command_names, frame_names, positioned = expected_tables()
    lines = [
        '"""MAVLink command (`MAV_CMD`) and frame (`MAV_FRAME`) names, for messages and checks.',
        "",
        f"Generated from pymavlink {version('pymavlink')} (ArduPilot dialect, a superset of",
        "common) by `python -m tests.mission.render_mavlink_names`; do not edit by hand.",
        '"""',
        "",
        "COMMAND_NAMES: dict[int, str] = {",
        *(f'    {value}: "{name}",' for value, name in sorted(command_names.items())),
        "}",
        "",
        "FRAME_NAMES: dict[int, str] = {",
        *(f'    {value}: "{name}",' for value, name in sorted(frame_names.items())),
        "}",
        "",
        "# Commands whose x/y (params 5/6) are a latitude/longitude (`hasLocation` in the XML).",
        "POSITION_COMMANDS: frozenset[int] = frozenset(",
        "    {",
        *(f"        {value}," for value in sorted(positioned)),
        "    }",
        ")",
    ]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(render(), end="")
