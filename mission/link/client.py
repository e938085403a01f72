"""`MissionClient`: upload (verified by read-back), download, clear and set current.

Mission files hold a home row at seq 0 (QGC WPL 110). With `home_row=True` a MISSION upload
follows the autopilot's profile (`profile`, else the one the vehicle's heartbeat names):
ArduPilot gets the home row as seq 0 (it answers it with its own home), PX4, which has no home
item, gets the mission without it, and the read-back is compared with what was sent. A
download with `home_row=True` puts a home row back in front of a PX4 mission.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from types import TracebackType

from mission.items import MissionItem, MissionType
from mission.link.compare import mission_differences
from mission.link.download import clear_items, download_items, set_current_item
from mission.link.errors import ConnectionFailedError, MissionDownloadError, MissionVerifyError
from mission.link.messages import (
    GCS_COMPONENT_ID,
    GCS_SYSTEM_ID,
    Heartbeat,
    MavAutopilot,
    MissionResult,
)
from mission.link.results import (
    ClearResult,
    DownloadResult,
    RetryPolicy,
    SetCurrentResult,
    UploadResult,
)
from mission.link.session import Clock, Session
from mission.link.transport import Transport
from mission.link.upload import UploadProgress, upload_items
from mission.profiles import AutopilotProfile, get_profile, profile_of_autopilot

log = logging.getLogger(__name__)


class MissionClient:
    """The GCS end of the mission protocol towards one vehicle. Every wait is bounded."""

    def __init__(
        self,
        transport: Transport,
        target_system: int = 1,
        target_component: int = 1,
        policy: RetryPolicy | None = None,
        clock: Clock = time.monotonic,
    ) -> None:
        self.transport = transport
        self.policy = policy or RetryPolicy()
        self.session = Session(transport, target_system, target_component, clock)

    @property
    def autopilot(self) -> int | None:
        """`MAV_AUTOPILOT` from the target's heartbeat, once one was seen."""
        return self.session.autopilot

    def wait_heartbeat(self, timeout_s: float = 5.0) -> Heartbeat:
        return self.session.wait_heartbeat(timeout_s)

    def mission_profile(
        self, profile: str | AutopilotProfile | None = None
    ) -> AutopilotProfile | None:
        """The profile missions follow: `profile`, else the heartbeat's autopilot (None when
        it is neither ArduPilot nor PX4: the items then go as they are)."""
        if profile is not None:
            return get_profile(profile)
        return profile_of_autopilot(self.autopilot)

    def profile_mismatch(self, profile: str | AutopilotProfile | None) -> str | None:
        """A warning when the heartbeat names another autopilot than `profile`; else None."""
        if profile is None:
            return None
        wanted, heard = get_profile(profile), profile_of_autopilot(self.autopilot)
        if heard is None or heard == wanted:
            return None
        return f"the vehicle's heartbeat says {heard.name}, but the mission goes as {wanted.name}"

    def upload(
        self,
        items: Sequence[MissionItem],
        mission_type: int = MissionType.MISSION,
        verify: bool = True,
        progress: UploadProgress | None = None,
        *,
        home_row: bool = False,
        profile: str | AutopilotProfile | None = None,
    ) -> UploadResult:
        """Upload `items` (renumbered 0..n-1); with `verify`, read back and compare.
        `progress(requested, total, resends)` follows the transfer (see `mission.link.upload`).
        `home_row`: seq 0 of `items` is a mission file's home row, sent or dropped as the
        profile (`mission_profile(profile)`) wants (MISSION uploads only; see the module doc).

        An upload whose final ACK never came is always read back: it succeeds only if the
        vehicle holds exactly the items. When that read-back is DENIED (the vehicle is still
        receiving: the last item was lost), the upload is restarted, at most `retries` times.

        Raises `MissionUploadError` (ACK code), `MissionTimeoutError` (phase, seq),
        `MissionVerifyError` (the read-back differs) - never returns an unaccepted upload.
        """
        started = self.session.clock()
        wire = list(items)
        if home_row and mission_type == MissionType.MISSION:
            chosen = self.mission_profile(profile)
            wire = chosen.wire_items(items) if chosen is not None else wire
        home_dropped = len(wire) < len(items)
        if home_dropped:
            log.debug("home row not sent: the autopilot has no home item")
        retries = 0
        for restart in range(self.policy.retries + 1):
            sent, resent, acked = upload_items(
                self.session, wire, mission_type, self.policy, progress
            )
            retries += resent
            if acked and not verify:
                return UploadResult(
                    items_sent=len(sent),
                    mission_type=mission_type,
                    retries=retries,
                    duration_s=self.session.clock() - started,
                    verified=False,
                    sent=sent,
                    home_row_dropped=home_dropped,
                )
            try:
                back = self.download(mission_type)
                break
            except MissionDownloadError as exc:
                # Unacknowledged, and the vehicle refuses to be read while it still receives
                # an upload: the last item never reached it (ArduPilot waits 1 s before it
                # asks again). The same GCS may restart its upload: do so.
                if acked or exc.result != MissionResult.DENIED or restart == self.policy.retries:
                    raise
                log.debug("read-back denied after an unacknowledged upload: uploading again")
                retries += 1
        skip = self._rewritten_seqs(mission_type, len(sent))
        problems = mission_differences(sent, back.items, skip)
        if problems:
            raise MissionVerifyError(problems)
        return UploadResult(
            items_sent=len(sent),
            mission_type=mission_type,
            retries=retries + back.retries,
            duration_s=self.session.clock() - started,
            verified=True,
            skipped_seqs=tuple(sorted(skip)),
            read_back=back.items,
            sent=sent,
            home_row_dropped=home_dropped,
        )

    def _rewritten_seqs(self, mission_type: int, count: int) -> frozenset[int]:
        # ArduPilot answers seq 0 of the mission with its own home position.
        if (
            mission_type == MissionType.MISSION
            and self.autopilot == MavAutopilot.ARDUPILOTMEGA
            and count > 0
        ):
            return frozenset({0})
        return frozenset()

    def download(
        self,
        mission_type: int = MissionType.MISSION,
        *,
        home_row: bool = False,
        profile: str | AutopilotProfile | None = None,
        home: MissionItem | None = None,
    ) -> DownloadResult:
        """The vehicle's list of `mission_type`, as it holds it; with `home_row` a MISSION list
        as a mission file: a PX4 mission gets `home` (else a placeholder) in front."""
        started = self.session.clock()
        items, retries = download_items(self.session, mission_type, self.policy)
        chosen = self.mission_profile(profile) if home_row else None
        if chosen is not None and mission_type == MissionType.MISSION:
            items = chosen.with_home_row(items, home)
        return DownloadResult(
            items=items,
            mission_type=mission_type,
            retries=retries,
            duration_s=self.session.clock() - started,
        )

    def clear(self, mission_type: int = MissionType.MISSION) -> ClearResult:
        started = self.session.clock()
        retries = clear_items(self.session, mission_type, self.policy)
        return ClearResult(mission_type, retries, self.session.clock() - started)

    def set_current(self, seq: int) -> SetCurrentResult:
        started = self.session.clock()
        retries = set_current_item(self.session, seq, self.policy)
        return SetCurrentResult(seq, retries, self.session.clock() - started)

    def close(self) -> None:
        self.transport.close()

    def __enter__(self) -> MissionClient:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def connect(
    url: str,
    target_system: int = 1,
    target_component: int = 1,
    timeout_s: float = 1.5,
    retries: int = 5,
    item_timeout_s: float = 0.25,
    heartbeat_timeout_s: float = 5.0,
    source_system: int = GCS_SYSTEM_ID,
    source_component: int = GCS_COMPONENT_ID,
) -> MissionClient:
    """Open `url` (udpin:/udpout:/tcp:/tcpin:/DEVICE,BAUD), wait for the target's heartbeat.

    Raises `ConnectionFailedError` when the link cannot be opened or stays silent.
    """
    from mission.link.mavlink_adapter import open_transport

    policy = RetryPolicy(timeout_s=timeout_s, item_timeout_s=item_timeout_s, retries=retries)
    transport = open_transport(url, source_system, source_component)
    client = MissionClient(transport, target_system, target_component, policy)
    try:
        client.wait_heartbeat(heartbeat_timeout_s)
    except ConnectionFailedError:
        client.close()
        raise
    log.debug("connected to %s, autopilot %s", url, client.autopilot)
    return client
