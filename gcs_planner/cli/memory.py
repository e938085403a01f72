"""Refuse a planning budget the machine cannot hold, before anything is allocated.

The estimate is the planning core's (`gcs_planner.planning.budget`); what is available comes from
`/proc/meminfo` (MemAvailable) where there is one. A budget is refused when it needs more than
`AVAILABLE_SHARE` of the available memory or more than the cap (`--max-memory-gb`).
"""

from __future__ import annotations

from pathlib import Path

from gcs_planner.cli.errors import BadInputError

AVAILABLE_SHARE = 0.8
DEFAULT_MAX_MEMORY_GB = 4.0
MEMINFO = Path("/proc/meminfo")
GIB = 2**30


def available_memory_bytes(meminfo: Path = MEMINFO) -> int | None:
    """MemAvailable in bytes, or None where the system does not say."""
    try:
        text = meminfo.read_text(encoding="ascii")
    except (OSError, UnicodeDecodeError):
        return None
    for line in text.splitlines():
        name, _, value = line.partition(":")
        if name == "MemAvailable":
            number, _, unit = value.strip().partition(" ")
            if number.isdigit():
                return int(number) * (1024 if unit.strip().lower() == "kb" else 1)
    return None


def check_memory(
    needed_bytes: int, budget: str, max_memory_gb: float, available_bytes: int | None
) -> None:
    """Raise BadInputError with the estimate when `needed_bytes` is more than is allowed."""
    needed = f"{budget} needs about {needed_bytes / GIB:,.1f} GiB"
    advice = "lower --particles or --nodes"
    if needed_bytes > max_memory_gb * GIB:
        raise BadInputError(
            f"{needed}, more than the --max-memory-gb cap of {max_memory_gb:g} GiB; {advice} "
            "(or raise the cap)"
        )
    if available_bytes is not None and needed_bytes > AVAILABLE_SHARE * available_bytes:
        raise BadInputError(
            f"{needed}, more than this machine has available "
            f"({available_bytes / GIB:,.1f} GiB); {advice}"
        )
