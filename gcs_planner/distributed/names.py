"""The names of this deployment's Redis keys, pub/sub channels and Celery queues.

Every name starts with the deployment's `redis_prefix`, so several deployments (or test runs)
share one Redis server without seeing each other."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class Names:
    prefix: str

    # Celery queues -----------------------------------------------------------------------------
    @property
    def plans_queue(self) -> str:
        return f"{self.prefix}.plans"

    def vehicle_queue(self, vehicle: str) -> str:
        """The queue of one vehicle's jobs: only `gcs-planner vehicles` consumes it."""
        return f"{self.prefix}.vehicle.{vehicle}"

    # plan events -------------------------------------------------------------------------------
    def plan_stream(self, plan_id: str) -> str:
        """A plan's recent events (a Redis stream): the backlog `Last-Event-ID` resumes from."""
        return f"{self.prefix}:plan:{plan_id}:events"

    @property
    def plan_channel_pattern(self) -> str:
        return f"{self.prefix}:plan-events:*"

    def plan_channel(self, plan_id: str) -> str:
        return f"{self.prefix}:plan-events:{plan_id}"

    def plan_cancel(self, plan_id: str) -> str:
        return f"{self.prefix}:plan:{plan_id}:cancel"

    # vehicles ----------------------------------------------------------------------------------
    def vehicle_state(self, vehicle: str) -> str:
        return f"{self.prefix}:vehicle:{vehicle}:state"

    def vehicle_track(self, vehicle: str) -> str:
        return f"{self.prefix}:vehicle:{vehicle}:track"

    @property
    def vehicle_channel_pattern(self) -> str:
        return f"{self.prefix}:vehicle-events:*"

    def vehicle_channel(self, vehicle: str) -> str:
        return f"{self.prefix}:vehicle-events:{vehicle}"

    # plan workers (task B) -----------------------------------------------------------------
    @property
    def celery_keyprefix(self) -> str:
        """What the broker and the result backend put before their keys (`make_celery`)."""
        return f"{self.prefix}:celery:"

    def broker_key(self, name: str) -> str:
        """A key the broker writes: a queue's list (`plans_queue`), `unacked`, ..."""
        return f"{self.celery_keyprefix}{name}"

    def worker_heartbeat(self, node: str) -> str:
        """Exists (with a TTL) while the plan worker `node` is alive: readiness."""
        return f"{self.prefix}:worker:{node}"

    @property
    def workers(self) -> str:
        """The set of plan worker nodes that have kept a heartbeat (stale ones are pruned)."""
        return f"{self.prefix}:workers"

    @property
    def sweep_lock(self) -> str:
        """Held for a moment by the API replica whose sweep runs (one at a time)."""
        return f"{self.prefix}:sweep-lock"

    # vehicles process (task C) ----------------------------------------------------------------
    def vehicle_owner(self, vehicle: str) -> str:
        """Which `gcs-planner vehicles` process runs the vehicle's link (a key with a TTL)."""
        return f"{self.prefix}:vehicle:{vehicle}:owner"

    # cluster-wide metrics (task D: distributed/cluster_metrics.py) ----------------------------
    @property
    def metric_plan_outcomes(self) -> str:
        """A hash: plans ended, by [algorithm, status], whichever process ended them."""
        return f"{self.prefix}:metrics:plan-outcomes"

    @property
    def metric_plan_durations(self) -> str:
        """A hash: the plan duration histogram by algorithm (bucket counts, sum, count)."""
        return f"{self.prefix}:metrics:plan-durations"

    @property
    def metric_upload_outcomes(self) -> str:
        """A hash: uploads finished, by [vehicle, outcome]."""
        return f"{self.prefix}:metrics:upload-outcomes"

    @property
    def pattern(self) -> str:
        """Every key of the deployment (what a test cleans up)."""
        return f"{self.prefix}:*"
