"""One spawned helper process, bounded in memory and time, for work on untrusted input.

Decoding an uploaded DEM and checking a scenario against its terrain allocate what the input asks
for; they run here, not in the API process: the helper's address space is capped (`RLIMIT_AS`), a
call that outlives its timeout kills the helper, and the next call starts a fresh one. Calls are
serialised (one at a time), so one bad input can only cost its own call. The helper dies with the
server (`gcs_planner.jobs.lifeline`).
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import threading
from collections.abc import Callable
from concurrent.futures import CancelledError, ProcessPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeoutError
from concurrent.futures.process import BrokenProcessPool
from typing import Any, TypeVar

from gcs_planner.jobs import lifeline

LOG = logging.getLogger(__name__)
T = TypeVar("T")
STOP_WAIT_S = 5.0
_ONE_THREAD = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


class IsolationError(Exception):
    """The helper could not finish a call; `reason` says why, in words a client may read."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


class IsolationTimeoutError(IsolationError):
    pass


class IsolationMemoryError(IsolationError):
    pass


class IsolationBusyError(IsolationError):
    pass


def _start_helper(parent_pid: int, max_bytes: int) -> None:
    """Runs first in the helper: die with the server, cap the address space, keep numeric
    libraries single-threaded."""
    import resource

    # The executor starts the helper from whichever thread calls first, which may end at once:
    # a parent-death signal would follow that thread, so only the watchdog.
    lifeline.arm(parent_pid, death_signal=False)
    for name in _ONE_THREAD:
        os.environ[name] = "1"
    resource.setrlimit(resource.RLIMIT_AS, (max_bytes, max_bytes))


def _ready() -> bool:
    import numpy  # noqa: F401 - imported once at start, not during the first request

    import gcs_planner.terrain_io  # noqa: F401

    return True


class IsolatedRunner:
    """Runs top-level (picklable) functions in one spawned process with a memory and time cap."""

    def __init__(self, memory_bytes: int, timeout_s: float, wait_s: float | None = None) -> None:
        self.memory_bytes = memory_bytes
        self.timeout_s = timeout_s
        self.wait_s = timeout_s if wait_s is None else wait_s
        self._context = multiprocessing.get_context("spawn")
        self._lock = threading.Lock()
        self._executor: ProcessPoolExecutor | None = None
        self._stopped = False

    def start(self) -> None:
        """Start the helper in the background (the first call would otherwise wait for it)."""
        threading.Thread(target=self._warm_up, name="isolation-warm-up", daemon=True).start()

    def stop(self) -> None:
        """Kill the helper; a call in progress (waited for up to `STOP_WAIT_S`) fails busy."""
        self._stopped = True
        if self._lock.acquire(timeout=STOP_WAIT_S):
            try:
                self._discard()
            finally:
                self._lock.release()
        elif self._executor is not None:
            self._kill(self._executor)

    def call(self, function: Callable[..., T], *args: Any) -> T:
        """`function(*args)` in the helper. Raises `IsolationError` (busy, timeout, memory, crash);
        the function's own exceptions are re-raised here."""
        if not self._lock.acquire(timeout=self.wait_s):
            raise IsolationBusyError(f"the checker is busy: no slot within {self.wait_s:.0f} s")
        try:
            if self._stopped:
                raise IsolationBusyError("the service is stopping")
            future = self._pool().submit(function, *args)
            try:
                return future.result(timeout=self.timeout_s)
            except FutureTimeoutError:
                self._discard()
                raise IsolationTimeoutError(f"took longer than {self.timeout_s:g} s") from None
            except MemoryError:
                self._discard()  # a process that ran out of memory may be in any state
                raise IsolationMemoryError(self._memory_reason()) from None
            except BrokenProcessPool:
                self._discard()
                raise IsolationMemoryError(self._memory_reason()) from None
            except CancelledError:
                raise IsolationBusyError("the service is stopping") from None
        finally:
            self._lock.release()

    def _memory_reason(self) -> str:
        return f"needs more than the {self.memory_bytes // (1 << 20)} MiB the checker may use"

    def _warm_up(self) -> None:
        try:
            self.call(_ready)
        except Exception as exc:  # noqa: BLE001 - the next call tries again; only log here
            LOG.warning("the isolated checker did not start: %r", exc)

    def _pool(self) -> ProcessPoolExecutor:
        if self._executor is None:
            self._executor = ProcessPoolExecutor(
                max_workers=1,
                mp_context=self._context,
                initializer=_start_helper,
                initargs=(os.getpid(), self.memory_bytes),
            )
        return self._executor

    def _discard(self) -> None:
        """Kill the helper (if any); the next call starts a new one."""
        executor, self._executor = self._executor, None
        if executor is None:
            return
        self._kill(executor)
        executor.shutdown(wait=True, cancel_futures=True)

    @staticmethod
    def _kill(executor: ProcessPoolExecutor) -> None:
        processes: dict[int, Any] = getattr(executor, "_processes", None) or {}
        for process in list(processes.values()):
            process.kill()
