"""The JSON that crosses between API replicas and `gcs-planner vehicles`: vehicle state, link
status and track points (in Redis), mission items, re-plan jobs and operation replies (as
Celery task arguments and results). Pure functions, each `*_to_json` undone by `*_from_json`.

A float that JSON cannot carry (NaN, as PX4's "unset" mission parameters are) travels as null
and comes back as NaN; every other value comes back equal.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, get_args

from gcs_planner.api.vehicle_backend import (
    FailureKind,
    FlownMission,
    VehicleOperationError,
)
from gcs_planner.replan.conflict import Cylinder
from gcs_planner.vehicles.commands import CommandReply
from gcs_planner.vehicles.live_link import LinkStatus
from gcs_planner.vehicles.replans import ReplanSpec
from gcs_planner.vehicles.track import TrackPoint
from mission.items import MissionItem
from mission.link.telemetry import (
    Battery,
    FenceState,
    MissionProgress,
    Position,
    VehicleState,
    Velocity,
)

_ITEM_FIELDS = tuple(field.name for field in dataclasses.fields(MissionItem))
_FAILURE_KINDS: frozenset[str] = frozenset(get_args(FailureKind))


def state_to_json(state: VehicleState) -> dict[str, Any]:
    return state.to_dict()


def state_from_json(data: dict[str, Any]) -> VehicleState:
    position, velocity = data.get("position"), data.get("velocity_m_s")
    return VehicleState(
        connected=bool(data["connected"]),
        last_heartbeat_s=data.get("last_heartbeat_s"),
        autopilot=data.get("autopilot"),
        vehicle_type=data.get("vehicle_type"),
        armed=data.get("armed"),
        mode=data.get("mode"),
        position=Position(**position) if position is not None else None,
        velocity_m_s=Velocity(**velocity) if velocity is not None else None,
        heading_deg=data.get("heading_deg"),
        mission=MissionProgress(**data.get("mission", {})),
        last_reached_seq=data.get("last_reached_seq"),
        battery=Battery(**data.get("battery", {})),
        fence=FenceState(**data.get("fence", {})),
    )


def status_to_json(status: LinkStatus) -> dict[str, Any]:
    return {"open": status.open, "opens": status.opens, "error": status.error}


def status_from_json(data: dict[str, Any]) -> LinkStatus:
    return LinkStatus(open=bool(data["open"]), opens=int(data["opens"]), error=data.get("error"))


def point_to_json(point: TrackPoint) -> list[float]:
    return [point.t_s, point.lat_deg, point.lon_deg, point.alt_amsl_m, point.alt_rel_m]


def point_from_json(data: list[float]) -> TrackPoint:
    t_s, lat_deg, lon_deg, alt_amsl_m, alt_rel_m = data
    return TrackPoint(t_s, lat_deg, lon_deg, alt_amsl_m, alt_rel_m)


def items_to_json(items: tuple[MissionItem, ...] | list[MissionItem]) -> list[list[Any]]:
    return [[_finite(getattr(item, name)) for name in _ITEM_FIELDS] for item in items]


def items_from_json(rows: list[list[Any]]) -> list[MissionItem]:
    items = []
    for row in rows:
        values: dict[str, Any] = {
            name: math.nan if value is None else value
            for name, value in zip(_ITEM_FIELDS, row, strict=True)
        }
        items.append(MissionItem(**values))
    return items


def _finite(value: Any) -> Any:
    return None if isinstance(value, float) and not math.isfinite(value) else value


def replan_to_json(spec: ReplanSpec) -> dict[str, Any]:
    return {
        "plan_id": spec.plan_id,
        "replan_of": spec.replan_of,
        "vehicle": spec.vehicle,
        "request": spec.request,
        "scenario": spec.scenario,
        "added": [dataclasses.asdict(cylinder) for cylinder in spec.added],
        "removed": list(spec.removed),
        "upload": spec.upload,
        "old_items": items_to_json(spec.old_items) if spec.old_items is not None else None,
    }


def replan_from_json(data: dict[str, Any]) -> ReplanSpec:
    old_items = data.get("old_items")
    return ReplanSpec(
        plan_id=data["plan_id"],
        replan_of=data["replan_of"],
        vehicle=data["vehicle"],
        request=data["request"],
        scenario=data["scenario"],
        added=tuple(Cylinder(**cylinder) for cylinder in data["added"]),
        removed=tuple(int(index) for index in data["removed"]),
        upload=bool(data["upload"]),
        old_items=tuple(items_from_json(old_items)) if old_items is not None else None,
    )


# replies of vehicle jobs: {"ok": ...} or {"error": {"kind", "detail", "result"}} -------------


def failure_to_json(error: VehicleOperationError) -> dict[str, Any]:
    return {"error": {"kind": error.kind, "detail": error.detail, "result": error.result}}


def raise_failure(reply: dict[str, Any]) -> None:
    """Raise the `VehicleOperationError` a reply carries (nothing for a successful one)."""
    error = reply.get("error")
    if error is None:
        return
    kind = error.get("kind")
    if kind not in _FAILURE_KINDS:
        kind = "link_failed"
    raise VehicleOperationError(kind, str(error.get("detail")), error.get("result"))


def command_to_json(reply: CommandReply) -> dict[str, Any]:
    return {"ok": dataclasses.asdict(reply)}


def command_from_json(reply: dict[str, Any]) -> CommandReply:
    raise_failure(reply)
    return CommandReply(**reply["ok"])


def mission_to_json(mission: FlownMission) -> dict[str, Any]:
    return {
        "ok": {
            "items": items_to_json(mission.items),
            "state": state_to_json(mission.state),
            "profile": mission.profile,
        }
    }


def mission_from_json(reply: dict[str, Any]) -> FlownMission:
    raise_failure(reply)
    data = reply["ok"]
    return FlownMission(items_from_json(data["items"]), state_from_json(data["state"]),
                        data["profile"])  # fmt: skip
