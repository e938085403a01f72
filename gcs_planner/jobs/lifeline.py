"""A worker process must not outlive the server that started it (a killed server cannot clean up).

Two mechanisms: on Linux the kernel sends SIGKILL when the parent goes (`prctl(PR_SET_PDEATHSIG)`),
and everywhere a daemon thread polls `os.getppid()`, which changes once the parent has died and
the process was re-parented. Both are armed first thing in the worker.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import signal
import sys
import threading
import time

PR_SET_PDEATHSIG = 1  # from <linux/prctl.h>
WATCHDOG_POLL_S = 0.5
PARENT_GONE_EXIT_CODE = 70


def set_parent_death_signal(sig: int = signal.SIGKILL) -> bool:
    """Ask the kernel to send `sig` when the parent dies; False where that is not available.

    Linux delivers it when the parent *thread* that started this process ends, so the pool
    starts its workers from its long-lived supervisor thread.
    """
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c"), use_errno=True)
        return int(libc.prctl(PR_SET_PDEATHSIG, sig, 0, 0, 0)) == 0
    except (OSError, AttributeError):
        return False


def exit_if_orphaned(parent_pid: int) -> None:
    """The parent may have died before the death signal was armed: then nothing would send it."""
    if os.getppid() != parent_pid:
        os._exit(PARENT_GONE_EXIT_CODE)


def start_parent_watchdog(parent_pid: int, poll_s: float = WATCHDOG_POLL_S) -> threading.Thread:
    """A daemon thread that ends this process (without cleanup) once `parent_pid` is no longer
    its parent."""

    def watch() -> None:
        while True:
            exit_if_orphaned(parent_pid)
            time.sleep(poll_s)

    thread = threading.Thread(target=watch, name="parent-watchdog", daemon=True)
    thread.start()
    return thread


def arm(parent_pid: int, death_signal: bool = True) -> None:
    """Both mechanisms, then the check that covers a parent that is already gone. Without
    `death_signal` (for a process started from a short-lived thread, e.g. by a
    ProcessPoolExecutor on a request thread) only the watchdog."""
    if death_signal:
        set_parent_death_signal()
    start_parent_watchdog(parent_pid)
    exit_if_orphaned(parent_pid)
