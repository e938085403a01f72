"""Plan and upload metrics of the whole deployment (scale-out mode), in Redis hashes.

Plans end in worker processes, re-plans and uploads in `gcs-planner vehicles`, cancellations and
the sweep's endings in API replicas: each process counts what it ended in three hashes under the
deployment's prefix (`Names.metric_plan_outcomes`, `metric_plan_durations`,
`metric_upload_outcomes`), and `ClusterCollector` reads them when a replica is scraped. So every
replica reports the same cluster-wide totals, under the names, types and labels of embedded mode.

Fields are JSON label lists: outcomes `[algorithm, status]` and `[vehicle, outcome]`; durations
`[algorithm, "le", bound]` (the count of runs that fell in that bucket alone, "+Inf" above the
last bound), `[algorithm, "sum"]` and `[algorithm, "count"]`, written together by one script.
Counting never fails what it counts: a Redis error is logged and the plan's result stands.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import redis
from prometheus_client.core import CounterMetricFamily, HistogramMetricFamily, Metric
from prometheus_client.registry import Collector
from prometheus_client.utils import floatToGoString

from gcs_planner.api.metrics import (
    PLAN_DURATION,
    PLAN_DURATION_HELP,
    PLAN_OUTCOMES,
    PLAN_OUTCOMES_HELP,
    PLAN_SECONDS_BUCKETS,
    UNKNOWN_ALGORITHM,
    UPLOAD_OUTCOMES,
    UPLOAD_OUTCOMES_HELP,
    RunClock,
    algorithm_of,
)
from gcs_planner.core.config import Settings
from gcs_planner.distributed.events import redis_client
from gcs_planner.distributed.names import Names
from gcs_planner.jobs.status import JobStatus
from gcs_planner.storage.db import Database
from gcs_planner.storage.plan_runs import PlanRunRepository, RunState
from gcs_planner.storage.plans import PlanRepository

LOG = logging.getLogger(__name__)
INF_BOUND = "+Inf"
# `le` spelled as prometheus_client spells it in embedded mode ("1.0"); the function is untyped
BOUNDS: tuple[str, ...] = tuple(
    str(floatToGoString(bound))  # type: ignore[no-untyped-call]
    for bound in PLAN_SECONDS_BUCKETS
)

# KEYS: outcomes, durations; ARGV: outcome field, then (all empty without a duration) bucket
# field, sum field, count field, seconds.
_PLAN_FINISHED_LUA = """
redis.call('HINCRBY', KEYS[1], ARGV[1], 1)
if ARGV[2] ~= '' then
  redis.call('HINCRBY', KEYS[2], ARGV[2], 1)
  redis.call('HINCRBYFLOAT', KEYS[2], ARGV[3], ARGV[5])
  redis.call('HINCRBY', KEYS[2], ARGV[4], 1)
end
return 1
"""


def label_field(*values: str) -> str:
    return json.dumps(list(values), separators=(",", ":"))


def bucket_bound(seconds: float) -> str:
    """The `le` of the one bucket a duration falls in (bounds are inclusive, as Prometheus')."""
    for bound, text in zip(PLAN_SECONDS_BUCKETS, BOUNDS, strict=True):
        if seconds <= bound:
            return text
    return INF_BOUND


@dataclass
class DurationTotals:
    buckets: dict[str, int] = field(default_factory=dict)  # non-cumulative, by `le`
    total_s: float = 0.0
    count: int = 0

    def cumulative(self) -> list[tuple[str, float]]:
        running, out = 0, []
        for bound in BOUNDS:
            running += self.buckets.get(bound, 0)
            out.append((bound, float(running)))
        out.append((INF_BOUND, float(self.count)))
        return out


@dataclass
class ClusterSnapshot:
    """The three hashes as read at one moment."""

    plan_outcomes: dict[tuple[str, str], float] = field(default_factory=dict)
    durations: dict[str, DurationTotals] = field(default_factory=dict)
    upload_outcomes: dict[tuple[str, str], float] = field(default_factory=dict)


class ClusterMetrics:
    """Counts plan and upload outcomes in Redis (an `OutcomeMeter`); `collector()` reads them."""

    def __init__(self, client: redis.Redis, names: Names) -> None:
        self.client, self.names = client, names
        self.clock = RunClock()  # re-plans started and finished in this process
        self._plan_finished = client.register_script(_PLAN_FINISHED_LUA)

    # counting ----------------------------------------------------------------------------------

    def plan_started(self, plan_id: str, algorithm: str) -> None:
        self.clock.start(plan_id)

    def plan_finished(self, plan_id: str, algorithm: str, status: JobStatus) -> None:
        self.record_plan(algorithm, status, self.clock.stop(plan_id))

    def record_plan(self, algorithm: str, status: JobStatus, seconds: float | None) -> bool:
        """Count one plan's final status, and its run's duration when it ran; False (logged)
        when Redis failed."""
        names = self.names
        args: list[str] = [label_field(algorithm, JobStatus(status).value), "", "", "", ""]
        if seconds is not None:
            args[1:] = [
                label_field(algorithm, "le", bucket_bound(seconds)),
                label_field(algorithm, "sum"),
                label_field(algorithm, "count"),
                repr(max(float(seconds), 0.0)),
            ]
        keys = [names.metric_plan_outcomes, names.metric_plan_durations]
        try:
            self._plan_finished(keys=keys, args=args)
        except redis.RedisError as exc:
            LOG.warning("plan outcome %s/%s not counted: %s", algorithm, status, exc)
            return False
        return True

    def upload_finished(self, vehicle: str, outcome: str) -> None:
        try:
            self.client.hincrby(self.names.metric_upload_outcomes, label_field(vehicle, outcome))
        except redis.RedisError as exc:
            LOG.warning("upload outcome %s/%s not counted: %s", vehicle, outcome, exc)

    # reading -----------------------------------------------------------------------------------

    def read(self) -> ClusterSnapshot:
        """The counts now (raises `redis.RedisError`)."""
        pipe = self.client.pipeline(transaction=True)
        pipe.hgetall(self.names.metric_plan_outcomes)
        pipe.hgetall(self.names.metric_plan_durations)
        pipe.hgetall(self.names.metric_upload_outcomes)
        outcomes, durations, uploads = pipe.execute()
        snapshot = ClusterSnapshot(plan_outcomes=_pairs(outcomes), upload_outcomes=_pairs(uploads))
        for labels, value in _fields(durations):
            if len(labels) < 2:
                continue
            totals = snapshot.durations.setdefault(labels[0], DurationTotals())
            if labels[1:] == ["sum"]:
                totals.total_s = float(value)
            elif labels[1:] == ["count"]:
                totals.count = int(float(value))
            elif len(labels) == 3 and labels[1] == "le":
                totals.buckets[labels[2]] = int(float(value))
        return snapshot

    def collector(self) -> ClusterCollector:
        return ClusterCollector(self)

    def close(self) -> None:
        self.client.close()


class ClusterCollector(Collector):
    """Yields the cluster-wide plan and upload metrics at scrape time (no samples, logged, while
    Redis does not answer: the replica's other metrics are still served)."""

    def __init__(self, metrics: ClusterMetrics) -> None:
        self.metrics = metrics

    def describe(self) -> Iterator[Metric]:  # without it, registering would read Redis
        yield from _families()

    def collect(self) -> Iterator[Metric]:
        duration, outcomes, uploads = _families()
        try:
            snapshot = self.metrics.read()
        except redis.RedisError as exc:
            LOG.warning("cluster metrics not read from Redis: %s", exc)
            yield from (duration, outcomes, uploads)
            return
        for algorithm, totals in sorted(snapshot.durations.items()):
            duration.add_metric([algorithm], totals.cumulative(), totals.total_s)
        for (algorithm, status), count in sorted(snapshot.plan_outcomes.items()):
            outcomes.add_metric([algorithm, status], count)
        for (vehicle, outcome), count in sorted(snapshot.upload_outcomes.items()):
            uploads.add_metric([vehicle, outcome], count)
        yield from (duration, outcomes, uploads)


class MeteredPlanRunRepository(PlanRunRepository):
    """Counts the plans that end without a run storing their result: cancelled while queued, or
    ended once their run died (in the worker's claim, the replica's cancel, the sweep). A run's
    own final result is counted by the worker (`worker_run.store_final`), which knows its
    algorithm and start without another query."""

    def __init__(self, db: Database, metrics: ClusterMetrics) -> None:
        super().__init__(db)
        self.metrics = metrics

    def end_unstarted(self, state: RunState, status: JobStatus, error: str) -> bool:
        ended = super().end_unstarted(state, status, error)
        if ended:
            self._count(state.plan_id, status)
        return ended

    def end_queued(self, plan_id: str, status: JobStatus, error: str) -> bool:
        ended = super().end_queued(plan_id, status, error)
        if ended:
            self._count(plan_id, status)
        return ended

    def _count(self, plan_id: str, status: JobStatus) -> None:
        record = PlanRepository(self.db).get(plan_id)
        algorithm = algorithm_of(record.request) if record is not None else UNKNOWN_ALGORITHM
        self.metrics.record_plan(algorithm, status, None)


def cluster_metrics(settings: Settings, client_name: str) -> ClusterMetrics:
    if settings.broker_url is None:
        raise ValueError("cluster metrics need GCS_PLANNER_BROKER_URL")
    return ClusterMetrics(
        redis_client(settings.broker_url, client_name), Names(settings.redis_prefix)
    )


def _families() -> tuple[HistogramMetricFamily, CounterMetricFamily, CounterMetricFamily]:
    return (
        HistogramMetricFamily(PLAN_DURATION, PLAN_DURATION_HELP, labels=["algorithm"]),
        CounterMetricFamily(PLAN_OUTCOMES, PLAN_OUTCOMES_HELP, labels=["algorithm", "status"]),
        CounterMetricFamily(UPLOAD_OUTCOMES, UPLOAD_OUTCOMES_HELP, labels=["vehicle", "outcome"]),
    )


def _fields(raw: dict[Any, Any]) -> Iterator[tuple[list[str], str]]:
    """A hash's (labels, value) pairs; a field that is not a JSON list of strings is skipped."""
    for key, value in raw.items():
        text = key.decode() if isinstance(key, bytes) else str(key)
        try:
            labels = json.loads(text)
        except ValueError:
            continue
        if isinstance(labels, list) and all(isinstance(label, str) for label in labels):
            yield labels, value.decode() if isinstance(value, bytes) else str(value)


def _pairs(raw: dict[Any, Any]) -> dict[tuple[str, str], float]:
    return {
        (labels[0], labels[1]): float(value) for labels, value in _fields(raw) if len(labels) == 2
    }
