"""The registry of live links: one `LiveLink` per configured vehicle, opened when the service
starts and closed when it stops. Uploads take their `MissionClient` from here
(`mission_client`), so telemetry, commands and mission transfers share each vehicle's link."""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field

from gcs_planner.core.config import Settings, VehicleConfig
from gcs_planner.vehicles.errors import LinkNotOpenError
from gcs_planner.vehicles.live_link import (
    SILENT_REOPEN_S,
    Backoff,
    LiveLink,
    TransportOpener,
    default_opener,
)
from mission.link.client import MissionClient
from mission.link.results import RetryPolicy


@dataclass(frozen=True, slots=True)
class LinkOptions:
    upload_timeout_s: float = 10.0  # per-message timeout of mission transfers
    command_timeout_s: float = 1.5  # COMMAND_LONG re-sent after this without a COMMAND_ACK
    command_retries: int = 3
    track_points: int = 6000
    backoff: Backoff = field(default_factory=Backoff)
    silent_reopen_s: float = SILENT_REOPEN_S

    @classmethod
    def from_settings(cls, settings: Settings) -> LinkOptions:
        return cls(
            upload_timeout_s=settings.upload_timeout_s,
            command_timeout_s=settings.command_timeout_s,
            command_retries=settings.command_retries,
            track_points=settings.track_points,
            backoff=Backoff(max_s=max(settings.link_retry_max_s, Backoff().first_s)),
        )


class VehicleLinks:
    def __init__(
        self,
        vehicles: Iterable[VehicleConfig],
        options: LinkOptions = LinkOptions(),
        opener: TransportOpener = default_opener,
    ) -> None:
        policy = RetryPolicy(timeout_s=options.upload_timeout_s)
        self.command_policy = RetryPolicy(
            timeout_s=options.command_timeout_s, retries=options.command_retries
        )
        self._links = {
            vehicle.name: LiveLink(
                vehicle,
                policy,
                options.track_points,
                opener=opener,
                backoff=options.backoff,
                silent_reopen_s=options.silent_reopen_s,
            )
            for vehicle in vehicles
        }

    def start(self) -> None:
        for link in self._links.values():
            link.start()

    def stop(self) -> None:
        for link in self._links.values():
            link.stop()

    def get(self, name: str) -> LiveLink | None:
        return self._links.get(name)

    def __iter__(self) -> Iterator[LiveLink]:
        return iter(self._links.values())

    def mission_client(self, vehicle: VehicleConfig, timeout_s: float) -> MissionClient:
        """A mission protocol client on the vehicle's live link (closing it leaves the link
        open), once the vehicle is heard: waits up to `timeout_s` for it. Raises
        `LinkNotOpenError` / `VehicleSilentError` (both `ConnectionFailedError`s)."""
        link = self._links.get(vehicle.name)
        if link is None:
            raise LinkNotOpenError(vehicle.name, "the vehicle is not configured")
        return link.wait_connected(timeout_s).mission_client()
