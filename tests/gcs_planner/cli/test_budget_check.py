"""The CLI's memory guard: what /proc/meminfo says, and when a budget is refused."""

from __future__ import annotations

from pathlib import Path

import pytest

from gcs_planner.cli.errors import BadInputError
from gcs_planner.cli.memory import GIB, available_memory_bytes, check_memory


def test_mem_available_is_read_in_bytes(tmp_path: Path) -> None:
    meminfo = tmp_path / "meminfo"
    meminfo.write_text("MemTotal:       24000000 kB\nMemAvailable:    2097152 kB\n")
    assert available_memory_bytes(meminfo) == 2 * GIB
    meminfo.write_text("MemTotal: 1 kB\n")
    assert available_memory_bytes(meminfo) is None
    assert available_memory_bytes(tmp_path / "absent") is None


def test_a_budget_is_refused_above_the_cap_or_most_of_what_is_available() -> None:
    check_memory(GIB, "budget", max_memory_gb=4.0, available_bytes=None)
    check_memory(GIB, "budget", max_memory_gb=4.0, available_bytes=2 * GIB)
    with pytest.raises(BadInputError, match=r"budget needs about 5\.0 GiB, more than the"):
        check_memory(5 * GIB, "budget", max_memory_gb=4.0, available_bytes=None)
    with pytest.raises(BadInputError, match=r"more than this machine has available \(1\.0 GiB\)"):
        check_memory(GIB, "budget", max_memory_gb=4.0, available_bytes=GIB)
