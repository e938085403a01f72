"""`gcs-planner vehicles` publishes each vehicle's state to Redis for every API replica.

- the state key (`Names.vehicle_state`): the state and link status, rewritten every `period_s`
  (4 Hz) with a TTL of `ttl_s`, so a vehicles process that dies shows as "link down" within
  `ttl_s` instead of a stale "open";
- the vehicle channel (`Names.vehicle_channel`): each change the link's `StateFeed` saw, in
  order (a change that lasted less than a period is published too);
- the track list (`Names.vehicle_track`): new positions appended, capped at the track's
  capacity.

A payload is `{"owner", "seq", "sent_s", "status", "state", "track_capacity"}`; `seq` grows with
every payload of one owner, so a mirror can drop one that arrives after a newer one.

The owner key (`Names.vehicle_owner`) says which process runs the vehicle's link; it is claimed
once at start (`claim_vehicles`) and renewed with every refresh.
"""

from __future__ import annotations

import asyncio
import functools
import json
import logging
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

import redis

from gcs_planner.distributed.names import Names
from gcs_planner.distributed.vehicle_wire import point_to_json, state_to_json, status_to_json
from gcs_planner.jobs.uploads import redact_connection
from gcs_planner.vehicles.live_link import LiveLink
from mission.link.telemetry import VehicleState

LOG = logging.getLogger(__name__)
PUBLISH_PERIOD_S = 0.25
STATE_TTL_S = 2.0
OWNER_TTL_S = 5.0
TRACK_TTL_S = 3600.0  # a track nobody appends to any more goes after an hour
# Renew the owner key only while it still names us (a plain PEXPIRE could extend another's).
_RENEW = """
if redis.call('get', KEYS[1]) == ARGV[1] then
    return redis.call('pexpire', KEYS[1], ARGV[2])
end
return redis.call('set', KEYS[1], ARGV[1], 'NX', 'PX', ARGV[2]) and 1 or 0
"""


class OwnedElsewhereError(Exception):
    """Another `gcs-planner vehicles` runs one of the vehicles."""


def claim_vehicles(
    client: redis.Redis, names: Names, vehicles: Sequence[str], owner: str, wait_s: float
) -> None:
    """Claim the owner key of every vehicle, waiting up to `wait_s` for a claim left by a
    process that died (it expires). Raises `OwnedElsewhereError` naming the holders."""
    deadline = time.monotonic() + wait_s
    pending = list(vehicles)
    while True:
        pending = [
            name
            for name in pending
            if not client.set(names.vehicle_owner(name), owner, nx=True, px=_ms(OWNER_TTL_S))
            and _text(client.get(names.vehicle_owner(name))) != owner
        ]
        if not pending or time.monotonic() >= deadline:
            break
        time.sleep(0.2)
    if pending:
        holders = ", ".join(
            f"{name!r} by {_text(client.get(names.vehicle_owner(name)))}" for name in pending
        )
        raise OwnedElsewhereError(
            f"vehicles already run by another gcs-planner vehicles: {holders}"
        )


def release_vehicles(
    client: redis.Redis, names: Names, vehicles: Sequence[str], owner: str
) -> None:
    """Give the vehicles up (a successor need not wait for the claims to expire)."""
    try:
        for name in vehicles:
            key = names.vehicle_owner(name)
            if _text(client.get(key)) == owner:
                client.delete(key)
    except redis.RedisError as exc:
        LOG.warning("vehicle claims not released (they expire in %s s): %s", OWNER_TTL_S, exc)


class StatePublisher:
    """Publishes the state of `links` from a thread of its own (`start` / `stop`)."""

    def __init__(
        self,
        links: Sequence[LiveLink],
        client: redis.Redis,
        names: Names,
        owner: str,
        period_s: float = PUBLISH_PERIOD_S,
        ttl_s: float = STATE_TTL_S,
    ) -> None:
        self.links, self.client, self.names, self.owner = links, client, names, owner
        self.period_s, self.ttl_s = period_s, ttl_s
        self._seq = 0
        self._track_after: dict[str, float | None] = {live.name: None for live in links}
        self._failing = False
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="vehicle-state", daemon=True)
        self._renew = client.register_script(_RENEW)

    def start(self) -> None:
        self._thread.start()

    def stop(self, timeout_s: float = 5.0) -> None:
        self._stop.set()
        if not self._thread.is_alive():
            return
        self._thread.join(timeout_s)
        keys = [self.names.vehicle_state(live.name) for live in self.links]
        try:
            self.client.delete(*keys)  # say "link down" now, not after the TTL
        except redis.RedisError as exc:
            LOG.warning("vehicle state not withdrawn: %s", exc)

    def refresh(self) -> None:
        """Rewrite every state key, append the new track points, renew the owner keys."""
        pipe = self.client.pipeline(transaction=False)
        newest: dict[str, float] = {}
        for live in self.links:
            payload = self._payload(live, live.state())
            pipe.set(self.names.vehicle_state(live.name), payload, px=_ms(self.ttl_s))
            points = live.track.since(self._track_after[live.name])
            if points:
                key = self.names.vehicle_track(live.name)
                pipe.rpush(key, *(json.dumps(point_to_json(point)) for point in points))
                pipe.ltrim(key, -live.track.capacity, -1)
                pipe.pexpire(key, _ms(TRACK_TTL_S))
                newest[live.name] = points[-1].t_s
        pipe.execute()
        self._track_after.update(newest)  # only once they are out: a failed refresh resends
        for live in self.links:
            key = self.names.vehicle_owner(live.name)
            if not self._renew(keys=[key], args=[self.owner, _ms(OWNER_TTL_S)]):
                LOG.error("vehicle %s: another gcs-planner vehicles claims it", live.name)

    def publish_change(self, live: LiveLink, state: VehicleState) -> None:
        channel = self.names.vehicle_channel(live.name)
        self.client.publish(channel, self._payload(live, state))

    # -- the thread --------------------------------------------------------------------------

    def _run(self) -> None:
        asyncio.run(self._main())

    async def _main(self) -> None:
        await asyncio.gather(self._refreshing(), *(self._following(live) for live in self.links))

    async def _refreshing(self) -> None:
        while not self._stop.is_set():
            self._guarded(self.refresh)
            await asyncio.sleep(self.period_s)

    async def _following(self, live: LiveLink) -> None:
        subscription, _ = live.feed.subscribe()
        try:
            while not self._stop.is_set():
                await subscription.wait(self.period_s)
                changes, _ = live.feed.take(subscription)
                for state in changes:
                    self._guarded(functools.partial(self.publish_change, live, state))
        finally:
            live.feed.unsubscribe(subscription)

    def _guarded(self, action: Callable[[], object]) -> None:
        """Run a Redis write; log the first failure of a run of them, and the recovery."""
        try:
            action()
        except redis.RedisError as exc:
            if not self._failing:
                LOG.warning("vehicle state cannot be published: %s (retrying)", exc)
            self._failing = True
            return
        if self._failing:
            LOG.info("vehicle state published again")
        self._failing = False

    def _payload(self, live: LiveLink, state: VehicleState) -> str:
        self._seq += 1
        status = status_to_json(live.status())
        if status["error"] is not None:
            status["error"] = redact_connection(status["error"], live.vehicle.url)
        return json.dumps(
            {
                "owner": self.owner,
                "seq": self._seq,
                "sent_s": time.time(),
                "status": status,
                "state": state_to_json(state),
                "track_capacity": live.track.capacity,
            }
        )


def _ms(seconds: float) -> int:
    return int(seconds * 1000)


def _text(value: Any) -> str | None:
    return value.decode() if isinstance(value, bytes) else value
