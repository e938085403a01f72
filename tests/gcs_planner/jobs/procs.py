"""Process inspection for the fault tests, from /proc (psutil is not a dependency): children of a
process, whether one still runs (a zombie does not), and waiting for processes to end."""

from __future__ import annotations

import contextlib
import os
import signal
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import TypeVar

PROC = Path("/proc")
T = TypeVar("T")


def _stat_fields(pid: int) -> list[str] | None:
    """The fields of /proc/PID/stat after the command name (which may hold spaces): the state is
    [0], the parent pid [1]."""
    try:
        text = (PROC / str(pid) / "stat").read_text()
    except (FileNotFoundError, ProcessLookupError, PermissionError):
        return None
    return text.rsplit(")", 1)[1].split()


def is_running(pid: int) -> bool:
    """True while the process exists and is not a zombie (an orphan may never be reaped)."""
    fields = _stat_fields(pid)
    return fields is not None and fields[0] not in ("Z", "X")


def children_of(pid: int) -> list[int]:
    children = []
    for entry in PROC.iterdir():
        if entry.name.isdigit():
            fields = _stat_fields(int(entry.name))
            if fields is not None and int(fields[1]) == pid and fields[0] not in ("Z", "X"):
                children.append(int(entry.name))
    return sorted(children)


def command_line(pid: int) -> str:
    try:
        return (PROC / str(pid) / "cmdline").read_bytes().replace(b"\0", b" ").decode()
    except (FileNotFoundError, ProcessLookupError):
        return ""


def is_resource_tracker(pid: int) -> bool:
    return "multiprocessing.resource_tracker" in command_line(pid)


def still_running_after(pids: Iterable[int], timeout_s: float) -> set[int]:
    """Wait up to `timeout_s` for every process to end; returns those still running."""
    waiting = set(pids)
    deadline = time.monotonic() + timeout_s
    while waiting and time.monotonic() < deadline:
        waiting = {pid for pid in waiting if is_running(pid)}
        time.sleep(0.02)
    return {pid for pid in waiting if is_running(pid)}


def kill_all(pids: Iterable[int]) -> None:
    """Cleanup after a failed test: SIGKILL each process (started by the test) still running."""
    for pid in pids:
        if is_running(pid):
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)


def wait_for(read: Callable[[], T], done: Callable[[T], bool], timeout_s: float = 60.0) -> T:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = read()
        if done(value):
            return value
        time.sleep(0.005)
    raise AssertionError(f"timed out; last value {read()!r}")
