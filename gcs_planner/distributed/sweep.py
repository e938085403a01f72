"""The sweep (scale-out mode): nothing the database has as queued or running is ever lost.

Every `sweep_interval_s`, in every API replica, under a short Redis lock (one sweep at a time):
- running plans whose lease ran out (their worker died) go back to the queue and are enqueued
  again, or fail with the local pool's `WORKER_DIED_REASON` once they have run `MAX_ATTEMPTS`
  times (or end cancelled, when that was asked);
- plans queued for longer than a grace period whose message is neither in the broker's queue nor
  in its unacknowledged set (delivered within that period) are enqueued again: Redis keeps
  nothing on disk, and a broker that lost its queue loses no plan; nor does a worker that died
  holding a message it had not started.
A message sent twice costs nothing: the worker's claim drops the second.
"""

from __future__ import annotations

import json
import logging
import secrets
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta
from typing import Any

import redis
from sqlalchemy.exc import SQLAlchemyError

from gcs_planner.distributed.names import Names
from gcs_planner.distributed.plan_tasks import plan_id_of_task
from gcs_planner.jobs.pool import CANCELLED_REASON, MAX_ATTEMPTS, WORKER_DIED_REASON
from gcs_planner.jobs.status import JobStatus
from gcs_planner.storage.plan_runs import PlanRunRepository, RunState

LOG = logging.getLogger(__name__)
MIN_GRACE_S = 2.0
PRIORITY_SEPARATOR = "\x06\x16"  # kombu's Redis transport: "<queue>\x06\x16<priority>" lists
PRIORITY_STEPS = (3, 6, 9)  # priority 0 is the queue's own list
UNACKED = "unacked"  # kombu's hash of delivered, unacknowledged messages, by delivery tag
UNACKED_INDEX = "unacked_index"  # and their delivery times (a sorted set)
_RELEASE_SCRIPT = """
if redis.call('GET', KEYS[1]) == ARGV[1] then return redis.call('DEL', KEYS[1]) end
return 0
"""


@dataclass
class SweepReport:
    requeued: list[str] = field(default_factory=list)  # running under a dead worker
    reenqueued: list[str] = field(default_factory=list)  # queued, but lost by the broker
    ended: list[str] = field(default_factory=list)  # failed (too many attempts) or cancelled


def grace_s(sweep_interval_s: float) -> float:
    """How long a queued plan may be out of the broker's sight (its message on its way)."""
    return max(MIN_GRACE_S, sweep_interval_s)


def messages_in_broker(client: redis.Redis, names: Names, delivered_after: float) -> set[str]:
    """The plans that have a message in the plans queue, or delivered since `delivered_after`
    (Unix time) and not acknowledged. A message a worker took longer ago without its plan
    starting was taken by a worker that died (kombu returns it only after its visibility
    timeout, an hour): it does not count."""
    queue = names.plans_queue
    lists = [queue, *(f"{queue}{PRIORITY_SEPARATOR}{step}" for step in PRIORITY_STEPS)]
    pipe = client.pipeline()
    for name in lists:
        pipe.lrange(names.broker_key(name), 0, -1)
    pipe.zrangebyscore(names.broker_key(UNACKED_INDEX), delivered_after, "+inf")
    *queued, recent = pipe.execute()
    plans = {_plan_of(raw) for messages in queued for raw in messages}
    if recent:
        unacked: list[Any] = client.hmget(names.broker_key(UNACKED), recent)
        plans.update(_plan_of(raw, unacked=True) for raw in unacked if raw is not None)
    plans.discard("")
    return plans


def _plan_of(raw: bytes | str, unacked: bool = False) -> str:
    try:
        message: Any = json.loads(raw)
        if unacked:  # [message, exchange, routing key]
            message = message[0]
        return plan_id_of_task(str(message["headers"]["id"]))
    except (ValueError, LookupError, TypeError):
        return ""  # not a plan message (another task on the queue)


class PlanSweep:
    def __init__(
        self,
        runs: PlanRunRepository,
        client: redis.Redis,
        names: Names,
        enqueue: Callable[[str], object],
        publish_record: Callable[[str], None],
        interval_s: float,
    ) -> None:
        self.runs, self.client, self.names = runs, client, names
        self.enqueue, self.publish_record = enqueue, publish_record
        self.interval_s = interval_s
        self._release = client.register_script(_RELEASE_SCRIPT)
        self._stopping = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        self._stopping.clear()
        self._thread = threading.Thread(target=self._run, name="plan-sweep", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stopping.set()
        if self._thread is not None:
            self._thread.join(self.interval_s + 10)

    def _run(self) -> None:
        while not self._stopping.wait(self.interval_s):
            try:
                self.sweep_locked()
            except (redis.RedisError, SQLAlchemyError) as exc:  # a server away: next time
                LOG.warning("plan sweep skipped: %s", exc)
            except Exception:  # a bug here must not end the sweeps of this replica
                LOG.exception("plan sweep hit an error; it carries on")

    def sweep_locked(self) -> SweepReport | None:
        """One sweep under the lock; None when another replica's sweep holds it."""
        token = secrets.token_hex(8)
        lock_ms = int(max(self.interval_s, MIN_GRACE_S) * 1000)
        if not self.client.set(self.names.sweep_lock, token, nx=True, px=lock_ms):
            return None
        try:
            return self.sweep_once()
        finally:
            self._release(keys=[self.names.sweep_lock], args=[token])

    def sweep_once(self) -> SweepReport:
        report = SweepReport()
        for state in self.runs.expired_runs():
            self._settle_expired(state, report)
        cutoff = datetime.now(UTC) - timedelta(seconds=grace_s(self.interval_s))
        queued = self.runs.queued_before(cutoff.isoformat(timespec="milliseconds"))
        if queued:
            in_broker = messages_in_broker(self.client, self.names, cutoff.timestamp())
            for state in queued:
                if state.cancel_requested:
                    if self.runs.end_queued(state.plan_id, JobStatus.CANCELLED, CANCELLED_REASON):
                        self._ended(state.plan_id, report)
                elif state.plan_id not in in_broker:
                    LOG.warning("plan %s: queued, but the broker lost it; enqueued", state.plan_id)
                    self.enqueue(state.plan_id)
                    report.reenqueued.append(state.plan_id)
        return report

    def _settle_expired(self, state: RunState, report: SweepReport) -> None:
        if state.cancel_requested:
            if self.runs.end_unstarted(state, JobStatus.CANCELLED, CANCELLED_REASON):
                self._ended(state.plan_id, report)
        elif state.attempts >= MAX_ATTEMPTS:
            if self.runs.end_unstarted(state, JobStatus.FAILED, WORKER_DIED_REASON):
                LOG.warning("plan %s failed: %s", state.plan_id, WORKER_DIED_REASON)
                self._ended(state.plan_id, report)
        elif self.runs.requeue_expired(state):
            LOG.warning("plan %s runs again: its worker %s died", state.plan_id, state.worker)
            self.publish_record(state.plan_id)
            self.enqueue(state.plan_id)
            report.requeued.append(state.plan_id)

    def _ended(self, plan_id: str, report: SweepReport) -> None:
        self.publish_record(plan_id)
        report.ended.append(plan_id)
