"""An API replica's view of the vehicles in scale-out mode, mirrored from what
`gcs-planner vehicles` publishes in Redis (`vehicle_publisher`); it never opens a link.

One thread per API process subscribes to the vehicle channels (each change, at once) and
reads every state key `REFRESH_S` (4 Hz). A vehicle whose state key is gone (its TTL ran out:
no vehicles process publishes it) or that has not been heard of for `STATE_TTL_S` is shown as
"link down" with `connected` false, never as a stale "open". Each `MirroredVehicle` offers
what the routes read of a `LiveLink`: `name`, `vehicle`, `status()`, `state()`, `feed` (fed
by the thread, for the event stream) and `track` (read from Redis on demand).
"""

from __future__ import annotations

import dataclasses
import json
import logging
import threading
import time
from collections.abc import Iterator, Sequence
from typing import Any

import redis

from gcs_planner.api.vehicle_backend import VehicleOperationError
from gcs_planner.core.config import Settings, VehicleConfig
from gcs_planner.distributed.names import Names
from gcs_planner.distributed.vehicle_publisher import STATE_TTL_S
from gcs_planner.distributed.vehicle_wire import point_from_json, state_from_json, status_from_json
from gcs_planner.vehicles.feed import StateFeed
from gcs_planner.vehicles.live_link import LinkStatus
from gcs_planner.vehicles.track import TrackPoint
from mission.link.telemetry import VehicleState

LOG = logging.getLogger(__name__)
REFRESH_S = 0.25
RETRY_S = 1.0
REDIS_TIMEOUT_S = 2.0
TRACK_FIRST_READ = 64  # the newest points read first when only recent ones are asked for
NOT_PUBLISHED = (
    "no state from `gcs-planner vehicles` for this vehicle: it is not running, "
    "does not run this vehicle, or cannot reach Redis"
)


class MirroredTrack:
    """The vehicle's track list in Redis (oldest first), read when asked."""

    def __init__(self, client: redis.Redis, key: str, capacity: int) -> None:
        self.client, self.key, self.capacity = client, key, capacity

    def since(self, since_s: float | None = None) -> list[TrackPoint]:
        """The points received after `since_s` (None: all), reading only the newest ones that
        can be: the list is in time order."""
        try:
            if since_s is None:
                return self._decode(self.client.lrange(self.key, 0, -1))
            count = TRACK_FIRST_READ
            while True:
                raw = self.client.lrange(self.key, -count, -1)
                points = self._decode(raw)
                if len(raw) < count or (points and points[0].t_s <= since_s):
                    return [point for point in points if point.t_s > since_s]
                count *= 4
        except redis.RedisError as exc:
            raise VehicleOperationError("broker", f"the track cannot be read: {exc}") from None

    @staticmethod
    def _decode(raw: list[Any]) -> list[TrackPoint]:
        return [point_from_json(json.loads(item)) for item in raw]


class MirroredVehicle:
    """One vehicle as published by the vehicles process (see the module docstring)."""

    def __init__(self, vehicle: VehicleConfig, track: MirroredTrack) -> None:
        self._vehicle = vehicle
        self._track = track
        self._feed = StateFeed()
        self._lock = threading.Lock()
        self._owner: str | None = None
        self._seq = 0
        self._status = LinkStatus(open=False, opens=0, error=NOT_PUBLISHED)
        self._state = VehicleState()
        self._heard_at: float | None = None  # monotonic time of the last payload
        self._lapsed = False  # its state key was found gone after that payload

    @property
    def name(self) -> str:
        return self._vehicle.name

    @property
    def vehicle(self) -> VehicleConfig:
        return self._vehicle

    @property
    def feed(self) -> StateFeed:
        return self._feed

    @property
    def track(self) -> MirroredTrack:
        return self._track

    @property
    def published(self) -> bool:
        """A vehicles process publishes this vehicle now."""
        with self._lock:
            return self._fresh(time.monotonic())

    def status(self) -> LinkStatus:
        with self._lock:
            if self._fresh(time.monotonic()):
                return self._status
            return LinkStatus(open=False, opens=self._status.opens, error=NOT_PUBLISHED)

    def state(self) -> VehicleState:
        with self._lock:
            now = time.monotonic()
            state, heard_at = self._state, self._heard_at
            if heard_at is None:
                return state
            age_s = state.last_heartbeat_s
            if age_s is not None:
                state = dataclasses.replace(state, last_heartbeat_s=age_s + now - heard_at)
            if not self._fresh(now):
                state = dataclasses.replace(state, connected=False)
            return state

    def apply(self, payload: dict[str, Any]) -> None:
        """Take a published payload (newer than the last one of its owner), and feed it."""
        owner, seq = payload.get("owner"), int(payload.get("seq", 0))
        with self._lock:
            if owner == self._owner and seq <= self._seq:
                return
            self._owner, self._seq = owner, seq
            self._status = status_from_json(payload["status"])
            self._state = state_from_json(payload["state"])
            self._heard_at, self._lapsed = time.monotonic(), False
            capacity = payload.get("track_capacity")
            if isinstance(capacity, int) and capacity > 0:
                self._track.capacity = capacity
        self.observe()

    def lapse(self) -> None:
        """Its state key is gone: nobody publishes the vehicle now."""
        with self._lock:
            self._lapsed = True
        self.observe()

    def observe(self) -> None:
        self._feed.observe(self.state)

    def _fresh(self, now: float) -> bool:
        heard_at = self._heard_at
        return heard_at is not None and not self._lapsed and now - heard_at <= STATE_TTL_S


class MirroredVehicles:
    """The registry of an API replica in scale-out mode (`start` runs the mirror's thread)."""

    def __init__(self, settings: Settings, vehicles: Sequence[VehicleConfig]) -> None:
        assert settings.broker_url is not None
        self.names = Names(settings.redis_prefix)
        self.client = redis.Redis.from_url(
            settings.broker_url,
            socket_timeout=REDIS_TIMEOUT_S,
            socket_connect_timeout=REDIS_TIMEOUT_S,
        )
        self._vehicles = {
            vehicle.name: MirroredVehicle(
                vehicle,
                MirroredTrack(
                    self.client, self.names.vehicle_track(vehicle.name), settings.track_points
                ),
            )
            for vehicle in vehicles
        }
        self._failing = False
        self._refreshed = threading.Event()  # the state keys were read once since `start`
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="vehicle-mirror", daemon=True)

    def start(self) -> None:
        if self._vehicles and not self._thread.is_alive():
            self._thread.start()

    def stop(self, timeout_s: float = 5.0) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout_s)
        self.client.close()

    def wait_refreshed(self, timeout_s: float) -> bool:
        """Until the state keys have been read once (an API replica that has just started
        knows nothing yet); False after `timeout_s`."""
        return self._refreshed.wait(timeout_s)

    def get(self, name: str) -> MirroredVehicle | None:
        return self._vehicles.get(name)

    def __iter__(self) -> Iterator[MirroredVehicle]:
        return iter(self._vehicles.values())

    def refresh(self) -> None:
        """Read every state key now (also what the thread does every `REFRESH_S`)."""
        names = list(self._vehicles)
        values = self.client.mget([self.names.vehicle_state(name) for name in names])
        for name, raw in zip(names, values, strict=True):
            vehicle = self._vehicles[name]
            if raw is None:
                vehicle.lapse()
            else:
                _apply(vehicle, raw)
        if self._failing:
            LOG.info("vehicle state read from Redis again")
        self._failing = False
        self._refreshed.set()

    # -- the thread --------------------------------------------------------------------------

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                self._follow()
            except (redis.RedisError, OSError) as exc:
                if not self._failing:
                    LOG.warning("vehicle state not readable from Redis: %s (retrying)", exc)
                self._failing = True
                for vehicle in self._vehicles.values():
                    vehicle.observe()  # each goes "link down" once its last state is too old
                self._stop.wait(RETRY_S)

    def _follow(self) -> None:
        pubsub = self.client.pubsub(ignore_subscribe_messages=True)
        try:
            pubsub.psubscribe(self.names.vehicle_channel_pattern)
            due = time.monotonic()
            while not self._stop.is_set():
                now = time.monotonic()
                if now >= due:
                    self.refresh()
                    due = now + REFRESH_S
                message = pubsub.get_message(timeout=max(due - time.monotonic(), 0.0))
                if message is not None and message.get("type") == "pmessage":
                    self._on_message(message)
        finally:
            pubsub.close()

    def _on_message(self, message: dict[str, Any]) -> None:
        channel = message["channel"]
        channel = channel.decode() if isinstance(channel, bytes) else str(channel)
        vehicle = self._vehicles.get(channel.rpartition(":")[2])
        if vehicle is not None:
            _apply(vehicle, message["data"])


def _apply(vehicle: MirroredVehicle, raw: Any) -> None:
    try:
        vehicle.apply(json.loads(raw))
    except (ValueError, KeyError, TypeError) as exc:
        LOG.warning("vehicle %s: unreadable state payload: %s", vehicle.name, exc)
