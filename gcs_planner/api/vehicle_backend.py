"""What the vehicle routes read and call, in both modes.

Embedded (no broker URL): `service.links` is the process's own `VehicleLinks` and the
operations run on them here (`LocalVehicleOperations`: the code path of the first release).
Scale-out (`GCS_PLANNER_BROKER_URL`): the links belong to `gcs-planner vehicles`; `service.links`
is a mirror of the state it publishes in Redis and every operation is a Celery task on the
vehicle's queue (`gcs_planner.distributed.vehicle_client`). An API replica never opens a link:
its upload runner gets clients that refuse (`refuse_direct_links`).

Operations raise `VehicleOperationError` with a `kind` the routes map to an HTTP status
(`HTTP_STATUS`), the same for a local failure and one reported back by the vehicles process.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal, Protocol

from gcs_planner.core.config import Settings, VehicleConfig
from gcs_planner.jobs.events import EventHub
from gcs_planner.jobs.uploads import UploadRunner
from gcs_planner.replan.policy import InfeasiblePolicy
from gcs_planner.storage.plans import PlanRepository
from gcs_planner.storage.terrains import TerrainRepository
from gcs_planner.storage.uploads import UploadRepository
from gcs_planner.vehicles.commands import CommandReply, run_command
from gcs_planner.vehicles.errors import LinkNotOpenError, VehicleSilentError
from gcs_planner.vehicles.feed import StateFeed
from gcs_planner.vehicles.links import LinkOptions, VehicleLinks
from gcs_planner.vehicles.live_link import LinkStatus, LiveLink
from gcs_planner.vehicles.replans import ReplanRunner, ReplanSpec
from gcs_planner.vehicles.track import TrackPoint
from mission.items import MissionItem
from mission.link.client import MissionClient
from mission.link.commands import (
    CommandRejectedError,
    CommandTimeoutError,
    CommandUnsupportedError,
)
from mission.link.errors import MissionLinkError
from mission.link.replace import profile_of
from mission.link.telemetry import VehicleState

CHECK_LOCK_TIMEOUT_S = 5.0  # a mission read waits this long for a re-plan under way

FailureKind = Literal[
    "refused",  # the vehicle answered COMMAND_ACK other than ACCEPTED
    "unsupported",  # the command or procedure cannot be expressed for this vehicle
    "timeout",  # the vehicle is silent or gave no final answer
    "not_open",  # no open link to the vehicle (or nobody runs it)
    "link_failed",  # the link ended during the operation
    "unreadable",  # the vehicle's mission cannot be read now
    "busy",  # a re-plan of the vehicle is under way
    "no_answer",  # scale-out: the vehicles process did not answer in time
    "expired",  # scale-out: the vehicles process took the job too late to run it
    "broker",  # scale-out: the broker (Redis) cannot be reached
]
HTTP_STATUS: dict[str, int] = {
    **dict.fromkeys(("refused", "unsupported", "busy"), 409),
    **dict.fromkeys(("timeout", "no_answer", "expired"), 504),
    **dict.fromkeys(("not_open", "link_failed", "unreadable", "broker"), 503),
}


class VehicleOperationError(Exception):
    """Why an operation on a vehicle did not happen (`kind`: see `FailureKind`)."""

    def __init__(self, kind: FailureKind, detail: str, result: str | None = None) -> None:
        super().__init__(detail)
        self.kind: FailureKind = kind
        self.detail = detail
        self.result = result  # the COMMAND_ACK result name of a refused command

    @property
    def status_code(self) -> int:
        return HTTP_STATUS[self.kind]


# what the routes read ---------------------------------------------------------------------------


class TrackView(Protocol):
    @property
    def capacity(self) -> int: ...

    def since(self, since_s: float | None = None) -> list[TrackPoint]: ...


class VehicleView(Protocol):
    """A configured vehicle as the routes see it: a `LiveLink`, or its mirror in scale-out."""

    @property
    def name(self) -> str: ...

    @property
    def vehicle(self) -> VehicleConfig: ...

    @property
    def feed(self) -> StateFeed: ...

    @property
    def track(self) -> TrackView: ...

    def status(self) -> LinkStatus: ...

    def state(self) -> VehicleState: ...


class VehicleRegistry(Protocol):
    def start(self) -> None: ...

    def stop(self) -> None: ...

    def get(self, name: str) -> VehicleView | None: ...

    def __iter__(self) -> Iterator[VehicleView]: ...


# what the routes call ---------------------------------------------------------------------------


@dataclass(frozen=True)
class FlownMission:
    """The mission a vehicle holds, its state when it was read and its profile."""

    items: list[MissionItem]
    state: VehicleState
    profile: str


class VehicleOperations(Protocol):
    def command(self, vehicle: str, action: str, seq: int | None) -> CommandReply:
        """Run a command and return the vehicle's ACCEPTED answer."""
        ...

    def download_mission(self, vehicle: str) -> FlownMission:
        """Read the mission the vehicle holds (not while a re-plan of it runs)."""
        ...

    def submit_upload(
        self, upload_id: str, vehicle: VehicleConfig, waypoints: str, parts: Mapping[str, str]
    ) -> None:
        """Start the stored (queued) upload `upload_id`."""
        ...

    def submit_replan(self, spec: ReplanSpec) -> None:
        """Start the stored (queued) re-plan `spec.plan_id`."""
        ...

    def close(self) -> None: ...


class LocalVehicleOperations:
    """The operations on this process's own links (embedded mode, and `gcs-planner vehicles`)."""

    def __init__(self, links: VehicleLinks, uploader: UploadRunner, replans: ReplanRunner) -> None:
        self.links, self.uploader, self.replans = links, uploader, replans

    def command(self, vehicle: str, action: str, seq: int | None) -> CommandReply:
        live = self._live(vehicle)
        try:
            return run_command(live, action, seq, self.links.command_policy)
        except CommandRejectedError as exc:
            raise VehicleOperationError("refused", str(exc), exc.result_name) from exc
        except CommandUnsupportedError as exc:
            raise VehicleOperationError("unsupported", str(exc)) from exc
        except (VehicleSilentError, CommandTimeoutError) as exc:
            raise VehicleOperationError("timeout", str(exc)) from exc
        except LinkNotOpenError as exc:
            raise VehicleOperationError("not_open", str(exc)) from exc
        except MissionLinkError as exc:  # the link ended during the command
            detail = f"the link to vehicle {vehicle!r} failed during the command: {exc}"
            raise VehicleOperationError("link_failed", detail) from exc

    def download_mission(self, vehicle: str) -> FlownMission:
        live = self._live(vehicle)
        lock = self.replans.vehicle_lock(vehicle)
        if not lock.acquire(timeout=CHECK_LOCK_TIMEOUT_S):
            raise VehicleOperationError("busy", f"a re-plan of vehicle {vehicle!r} is under way")
        try:
            link = live.connected_link()
            with link.mission_client() as client:
                items = list(client.download().items)
            return FlownMission(items, live.state(), profile_of(link))
        except (LinkNotOpenError, VehicleSilentError, MissionLinkError) as exc:
            detail = f"cannot read the mission of vehicle {vehicle!r}: {exc}"
            raise VehicleOperationError("unreadable", detail) from exc
        except ValueError as exc:  # an autopilot the in-flight replacement does not support
            raise VehicleOperationError("unsupported", str(exc)) from exc
        finally:
            lock.release()

    def submit_upload(
        self, upload_id: str, vehicle: VehicleConfig, waypoints: str, parts: Mapping[str, str]
    ) -> None:
        self.uploader.submit(upload_id, vehicle, waypoints, parts)

    def submit_replan(self, spec: ReplanSpec) -> None:
        self.replans.submit(spec.job(self._live(spec.vehicle)))

    def close(self) -> None:
        """Nothing to release: the runners and links stop with the service."""

    def _live(self, vehicle: str) -> LiveLink:
        live = self.links.get(vehicle)
        if live is None:
            raise VehicleOperationError("not_open", f"vehicle {vehicle!r} is not configured here")
        return live


# the service's wiring ---------------------------------------------------------------------------


class EventPublisher(Protocol):
    def publish(self, plan_id: str, event: dict[str, Any]) -> object: ...


class RelayHub(EventHub):
    """An `EventHub` whose events are published by another hub (the Redis one in scale-out
    mode): the re-plan runner takes an `EventHub`."""

    def __init__(self, target: EventPublisher) -> None:
        super().__init__()
        self.target = target

    def publish(self, plan_id: str, event: dict[str, Any]) -> None:
        self.target.publish(plan_id, event)


@dataclass(frozen=True)
class VehicleBackend:
    links: VehicleRegistry
    uploader: UploadRunner
    replans: ReplanRunner
    operations: VehicleOperations


def refuse_direct_links(vehicle: VehicleConfig, timeout_s: float) -> MissionClient:
    """The mission clients of an API replica in scale-out mode: none (it never opens a link)."""
    raise LinkNotOpenError(vehicle.name, "vehicle links are run by `gcs-planner vehicles`")


def settle_uploads(settings: Settings, uploads: UploadRepository) -> int:
    """On start, fail the uploads a previous run left unfinished; how many. In scale-out mode
    none: other replicas' uploads are under way, and `gcs-planner vehicles` settles its own."""
    return 0 if settings.scale_out else uploads.recover_after_restart()


def build_vehicle_backend(
    settings: Settings,
    vehicles: Sequence[VehicleConfig],
    plans: PlanRepository,
    uploads: UploadRepository,
    terrains: TerrainRepository,
    hub: EventPublisher,
) -> VehicleBackend:
    """The service's links, upload runner, re-plan runner and vehicle operations."""
    policy = InfeasiblePolicy(settings.replan_on_infeasible)
    runner_hub = hub if isinstance(hub, EventHub) else RelayHub(hub)
    replans = ReplanRunner(plans, uploads, terrains, runner_hub, policy)
    if settings.scale_out:
        from gcs_planner.distributed.vehicle_client import RemoteVehicleOperations
        from gcs_planner.distributed.vehicle_mirror import MirroredVehicles

        mirror = MirroredVehicles(settings, vehicles)
        uploader = UploadRunner(
            uploads, settings.upload_threads, settings.upload_timeout_s, refuse_direct_links
        )
        remote = RemoteVehicleOperations(settings, mirror, plans, uploads, hub)
        return VehicleBackend(mirror, uploader, replans, remote)
    links = VehicleLinks(vehicles, LinkOptions.from_settings(settings))
    uploader = UploadRunner(
        uploads,
        settings.upload_threads,
        settings.upload_timeout_s,
        clients=links.mission_client,  # uploads share each vehicle's live link
    )
    return VehicleBackend(
        links, uploader, replans, LocalVehicleOperations(links, uploader, replans)
    )
