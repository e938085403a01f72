"""One plan worker process as the pool sees it: the process, its pipe, the job it runs.

The pool's supervisor thread owns the slots: it starts, reads and reaps them. Request threads only
send to a slot (`RunJob`, `CancelJob`), under the pool's lock.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from multiprocessing.connection import Connection
from multiprocessing.context import SpawnContext, SpawnProcess
from typing import Any

from gcs_planner.jobs.messages import FromWorker, ToWorker
from gcs_planner.jobs.worker import JobFn, WorkerConfig, worker_main

LOG = logging.getLogger(__name__)
STOP_TIMEOUT_S = 5.0
START_BACKOFF_S = (0.5, 1.0, 2.0, 5.0, 10.0, 30.0)  # after 1, 2, ... starts that never got ready


@dataclass
class QueuedJob:
    plan_id: str
    payload: dict[str, Any]
    job: JobFn
    attempt: int = 1
    cancel_requested: bool = False


@dataclass(frozen=True)
class WorkerState:
    """What `PlanPool.workers()` reports for one slot."""

    index: int
    pid: int | None
    ready: bool
    plan_id: str | None


class WorkerSlot:
    def __init__(self, index: int) -> None:
        self.index = index
        self.process: SpawnProcess | None = None
        self.conn: Connection | None = None
        self.ready = False  # warmed up and answering
        self.reachable = False  # its pipe took the last message sent
        self.job: QueuedJob | None = None
        self.failed_starts = 0
        self.start_after_s = 0.0  # time.monotonic() before which no new process is started

    @property
    def running(self) -> bool:
        return self.process is not None

    @property
    def idle(self) -> bool:
        return self.ready and self.reachable and self.job is None

    @property
    def sentinel(self) -> int | None:
        return self.process.sentinel if self.process is not None else None

    def state(self) -> WorkerState:
        pid = self.process.pid if self.process is not None else None
        plan_id = self.job.plan_id if self.job is not None else None
        return WorkerState(self.index, pid, self.ready, plan_id)

    def start(self, context: SpawnContext, config: WorkerConfig) -> None:
        parent_end, child_end = context.Pipe(duplex=True)
        process = context.Process(
            target=worker_main,
            args=(child_end, config),
            name=f"plan-worker-{self.index}",
            daemon=True,
        )
        try:
            process.start()
        except BaseException:
            parent_end.close()
            raise
        finally:
            child_end.close()  # the worker holds its end: EOF here means it has gone
        self.process, self.conn = process, parent_end
        self.ready, self.reachable = False, True

    def send(self, message: ToWorker) -> bool:
        """False when the worker cannot take it (it died; its sentinel will say so)."""
        if self.conn is None:
            return False
        try:
            self.conn.send(message)
        except (OSError, ValueError):
            self.reachable = False
            return False
        return True

    def receive(self) -> list[FromWorker]:
        """Everything the worker has sent so far; on a closed pipe the worker is made to exit
        (no pipe, no use), and its sentinel then ends the slot."""
        messages: list[FromWorker] = []
        conn = self.conn
        if conn is None:
            return messages
        try:
            while conn.poll():
                messages.append(conn.recv())
        except (EOFError, OSError):
            if self.process is not None and self.process.exitcode is None:
                self.process.kill()
        return messages

    def reap(self) -> int | None:
        """The process has ended: close everything, count a start that never got ready; returns
        the exit code."""
        process, self.process = self.process, None
        exit_code = None
        if process is not None:
            process.join(STOP_TIMEOUT_S)
            if process.exitcode is None:  # its pipe closed but it lingers
                process.kill()
                process.join(STOP_TIMEOUT_S)
            exit_code = process.exitcode
            if exit_code is not None:
                process.close()
        if self.conn is not None:
            self.conn.close()
            self.conn = None
        self.failed_starts = 0 if self.ready else self.failed_starts + 1
        self.ready = self.reachable = False
        self.job = None
        return exit_code

    def next_start_delay_s(self, backoff_s: tuple[float, ...] = START_BACKOFF_S) -> float:
        if self.failed_starts == 0:
            return 0.0
        return backoff_s[min(self.failed_starts, len(backoff_s)) - 1]

    def stop(self) -> None:
        """Terminate the process (the job it runs is abandoned) and wait for it."""
        process = self.process
        if process is not None and process.is_alive():
            process.terminate()
            process.join(STOP_TIMEOUT_S)
        self.reap()
