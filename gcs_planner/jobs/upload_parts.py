"""A plan's parts (mission, fence, rally) uploaded over one link, each with its `mission_type`
and verified by reading it back, in that order; the first part that fails ends the upload.

The outcome is one `UploadOutcome`: verified when every part is; the ACK, timeout and error of
the part that failed (its error prefixed with the part's name; a link that cannot be opened
fails before any part); `readback` is the first part's comparison plus `parts`, one entry per
part: part, mission_type, status (verified, failed or not_sent), items_sent and the part's own
ACK, timeout, error and read-back comparison.

The mission's home row (seq 0) is sent as the vehicle's profile wants: the configured
`VehicleConfig.profile` (a warning is logged when the heartbeat names another autopilot), else
the heartbeat's; PX4 gets the mission without it, and the read-back is compared with what was
sent (`items_sent` counts it).
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable, Mapping
from typing import Any

from gcs_planner.core.config import VehicleConfig
from gcs_planner.storage.uploads import UploadOutcome
from gcs_planner.vehicles.clients import MissionClients, connect_directly
from mission.formats.fence_files import read_fence_waypoints, read_rally_waypoints
from mission.formats.waypoints import read_waypoints
from mission.items import MissionItem, MissionType
from mission.link import (
    ConnectionFailedError,
    MissionAckError,
    MissionClient,
    MissionLinkError,
    MissionTimeoutError,
    MissionVerifyError,
)
from mission.link.compare import mission_differences

LOG = logging.getLogger(__name__)
PART_NAMES = ("mission", "fence", "rally")
PART_EXPORTS = {
    "mission": "mission.waypoints",
    "fence": "fence.waypoints",
    "rally": "rally.waypoints",
}
_MISSION_TYPES = {
    "mission": MissionType.MISSION,
    "fence": MissionType.FENCE,
    "rally": MissionType.RALLY,
}
Parts = list[tuple[str, int, list[MissionItem]]]  # (part name, mission_type, items)
_READERS: dict[str, Callable[[str], list[MissionItem]]] = {
    "mission": read_waypoints,
    "fence": read_fence_waypoints,
    "rally": read_rally_waypoints,
}


def configured_profile(vehicle: VehicleConfig) -> str | None:
    """The profile a vehicle was configured with; None when it was left to its default (the
    vehicle's heartbeat then decides whether the mission's home row is sent)."""
    return vehicle.profile if "profile" in vehicle.model_fields_set else None


def warn_on_mismatch(client: MissionClient, vehicle: VehicleConfig) -> str | None:
    """The configured profile, logging a warning when the vehicle's heartbeat disagrees."""
    profile = configured_profile(vehicle)
    mismatch = client.profile_mismatch(profile)
    if mismatch is not None:
        LOG.warning("vehicle %r: %s (as configured)", vehicle.name, mismatch)
    return profile


def upload_parts(
    vehicle: VehicleConfig,
    texts: Mapping[str, str],
    timeout_s: float,
    clients: MissionClients = connect_directly,
) -> UploadOutcome:
    """Upload `texts` (part name -> `.waypoints` text, in upload order); see the module doc."""
    parts: Parts = [
        (name, int(_MISSION_TYPES[name]), _READERS[name](text)) for name, text in texts.items()
    ]
    outcomes: list[UploadOutcome | None] = [None] * len(parts)
    try:
        with clients(vehicle, timeout_s) as client:
            profile = warn_on_mismatch(client, vehicle)
            for index, (_, mission_type, items) in enumerate(parts):
                outcome = _upload_part(client, mission_type, items, profile)
                outcomes[index] = outcome
                if not outcome.verified:
                    break
    except ConnectionFailedError as exc:
        failed = UploadOutcome(verified=False, timed_out=True, error=str(exc), items_sent=0)
        return dataclasses.replace(failed, readback=_readback(parts, outcomes))
    return _summary(parts, outcomes)


def _upload_part(
    client: MissionClient, mission_type: int, items: list[MissionItem], profile: str | None
) -> UploadOutcome:
    sent = len(items)
    try:
        result = client.upload(items, mission_type=mission_type, home_row=True, profile=profile)
    except MissionTimeoutError as exc:
        return UploadOutcome(verified=False, timed_out=True, error=str(exc), items_sent=sent)
    except MissionAckError as exc:
        name = exc.result.name if exc.result is not None else None
        return UploadOutcome(
            verified=False, ack_code=exc.ack_code, ack_name=name, error=str(exc), items_sent=sent
        )
    except MissionVerifyError as exc:
        readback = readback_comparison(False, sent, None, (), exc.mismatches)
        return UploadOutcome(verified=False, error=str(exc), items_sent=sent, readback=readback)
    except MissionLinkError as exc:
        return UploadOutcome(verified=False, error=str(exc), items_sent=sent)
    skipped = tuple(int(seq) for seq in result.skipped_seqs)
    differences = mission_differences(result.sent, result.read_back, frozenset(skipped))
    matches = result.verified and not differences
    readback = readback_comparison(
        matches, result.items_sent, len(result.read_back), skipped, differences
    )
    error = None if matches else "the read-back differs from the uploaded items"
    return UploadOutcome(
        verified=matches, error=error, items_sent=result.items_sent, readback=readback
    )


def _summary(parts: Parts, outcomes: list[UploadOutcome | None]) -> UploadOutcome:
    done = [(name, o) for (name, _, _), o in zip(parts, outcomes, strict=True) if o is not None]
    failed = next(((name, o) for name, o in done if not o.verified), None)
    items_sent = sum(o.items_sent or 0 for _, o in done)
    readback = _readback(parts, outcomes)
    if failed is None:
        return UploadOutcome(verified=True, items_sent=items_sent, readback=readback)
    name, outcome = failed
    return dataclasses.replace(
        outcome, error=f"{name}: {outcome.error}", items_sent=items_sent, readback=readback
    )


def _readback(parts: Parts, outcomes: list[UploadOutcome | None]) -> dict[str, Any]:
    first = next((o.readback for o in outcomes if o is not None and o.readback), None)
    entries = []
    for (name, mission_type, items), outcome in zip(parts, outcomes, strict=True):
        entry: dict[str, Any] = {"part": name, "mission_type": int(mission_type)}
        if outcome is None:
            entry.update(status="not_sent", items_sent=0, items=len(items))
        else:
            entry.update(
                status="verified" if outcome.verified else "failed",
                items_sent=outcome.items_sent,
                items=len(items),
                ack_code=outcome.ack_code,
                ack_name=outcome.ack_name,
                timed_out=outcome.timed_out,
                error=outcome.error,
                readback=outcome.readback,
            )
        entries.append(entry)
    base = first or readback_comparison(False, 0, None, (), [])
    return {**base, "parts": entries}


def readback_comparison(
    matches: bool,
    items_sent: int,
    items_read: int | None,
    skipped: tuple[int, ...],
    differences: list[str],
) -> dict[str, Any]:
    return {
        "matches": matches,
        "items_sent": items_sent,
        "items_read": items_read,
        "skipped_seqs": list(skipped),
        "differences": differences,
    }
