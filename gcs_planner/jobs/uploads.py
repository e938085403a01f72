"""Mission uploads to configured vehicles, in a small thread pool (the work is waiting on a link).

An upload reads the plan's exported `.waypoints` and sends it with the mission protocol client
(without its home row to PX4, see `upload_parts`), which reads it back; the outcome (ACK code or
timeout, read-back comparison with what was sent) goes to SQLite.
"""

from __future__ import annotations

import dataclasses
import logging
import threading
from collections.abc import Mapping
from concurrent.futures import ThreadPoolExecutor

from gcs_planner.core.config import VehicleConfig
from gcs_planner.jobs.upload_parts import readback_comparison, upload_parts, warn_on_mismatch
from gcs_planner.storage.uploads import UploadOutcome, UploadRepository
from gcs_planner.vehicles.clients import MissionClients, connect_directly
from mission.formats.waypoints import read_waypoints
from mission.link import (
    ConnectionFailedError,
    MissionAckError,
    MissionLinkError,
    MissionTimeoutError,
    MissionVerifyError,
)
from mission.link.compare import mission_differences

LOG = logging.getLogger(__name__)
CONNECTION_REDACTED = "<vehicle connection>"
UNEXPECTED_FAILURE = "the upload failed unexpectedly; the server log has the details"


def redact_connection(text: str, url: str) -> str:
    """`text` without the vehicle's connection string or its address: configuration is not
    shown to clients (errors of the link name the URL they could not open)."""
    device = url.split(",", 1)[0]
    _, _, address = device.partition(":")
    host = address.rpartition(":")[0]
    secrets = {url, device, address, f"udpin:{address}" if address else "", host}
    for secret in sorted((s for s in secrets if len(s) >= 3), key=len, reverse=True):
        text = text.replace(secret, CONNECTION_REDACTED)
    return text


class UploadRunner:
    """Runs uploads in threads, one at a time per vehicle (a vehicle takes one transfer at once)."""

    def __init__(
        self,
        uploads: UploadRepository,
        threads: int,
        timeout_s: float,
        clients: MissionClients = connect_directly,
    ) -> None:
        self.uploads = uploads
        self.timeout_s = timeout_s
        self.clients = clients  # the service's: a client on the vehicle's live link
        self._executor = ThreadPoolExecutor(max_workers=threads, thread_name_prefix="upload")
        self._locks_guard = threading.Lock()
        self._vehicle_locks: dict[str, threading.Lock] = {}

    def _vehicle_lock(self, name: str) -> threading.Lock:
        with self._locks_guard:
            return self._vehicle_locks.setdefault(name, threading.Lock())

    def submit(
        self,
        upload_id: str,
        vehicle: VehicleConfig,
        waypoints_text: str,
        parts: Mapping[str, str] | None = None,
    ) -> None:
        """Upload the mission text, or with `parts` each part's text (`upload_parts`)."""
        self._executor.submit(self._run, upload_id, vehicle, waypoints_text, parts)

    def stop(self) -> None:
        self._executor.shutdown(wait=True, cancel_futures=True)

    def _run(
        self,
        upload_id: str,
        vehicle: VehicleConfig,
        waypoints_text: str,
        parts: Mapping[str, str] | None = None,
    ) -> None:
        with self._vehicle_lock(vehicle.name):
            if not self.uploads.mark_running(upload_id):
                return
            try:
                if parts is None:
                    outcome = upload_mission(vehicle, waypoints_text, self.timeout_s, self.clients)
                else:
                    outcome = upload_parts(vehicle, parts, self.timeout_s, self.clients)
            except Exception:  # an upload must end with a status, whatever went wrong
                LOG.exception("upload %s failed unexpectedly", upload_id)
                outcome = UploadOutcome(verified=False, error=UNEXPECTED_FAILURE)
            if outcome.error is not None:
                error = redact_connection(outcome.error, vehicle.url)
                outcome = dataclasses.replace(outcome, error=error)
            self.uploads.finish(upload_id, outcome)


def upload_mission(
    vehicle: VehicleConfig,
    waypoints_text: str,
    timeout_s: float,
    clients: MissionClients = connect_directly,
) -> UploadOutcome:
    """Upload and read back; link failures become a failed outcome naming the ACK or timeout."""
    items = read_waypoints(waypoints_text)
    sent = len(items)
    try:
        with clients(vehicle, timeout_s) as client:
            profile = warn_on_mismatch(client, vehicle)
            result = client.upload(items, home_row=True, profile=profile)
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
    except ConnectionFailedError as exc:
        return UploadOutcome(verified=False, timed_out=True, error=str(exc), items_sent=0)
    except MissionLinkError as exc:
        return UploadOutcome(verified=False, error=str(exc), items_sent=sent)
    skipped = tuple(int(seq) for seq in result.skipped_seqs)
    differences = mission_differences(result.sent, result.read_back, frozenset(skipped))
    matches = result.verified and not differences
    readback = readback_comparison(
        matches, result.items_sent, len(result.read_back), skipped, differences
    )
    return UploadOutcome(
        verified=matches,
        error=None if matches else "the read-back differs from the uploaded mission",
        items_sent=result.items_sent,
        readback=readback,
    )
