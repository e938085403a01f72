"""The operator's commands to a vehicle, over its live link, one at a time per vehicle.

`run_command` raises what the caller maps to an answer: `LinkNotOpenError` /
`VehicleSilentError` (the vehicle cannot be reached now), `CommandRejectedError` (a
`COMMAND_ACK` other than ACCEPTED, with its `MAV_RESULT` name), `CommandUnsupportedError`,
`CommandTimeoutError` (no final ACK) and `TransportClosedError` (the link ended meanwhile).
"""

from __future__ import annotations

from dataclasses import dataclass

from gcs_planner.vehicles.live_link import LiveLink
from mission.items import command_name
from mission.link.actions import VehicleCommander
from mission.link.results import RetryPolicy
from mission.link.session import Session
from mission.link.vehicle_link import COMMAND_KINDS


@dataclass(frozen=True, slots=True)
class CommandReply:
    command: str  # the action asked for: arm, start, set_current...
    mav_command: str  # the MAVLink command sent, e.g. COMPONENT_ARM_DISARM
    result: str  # the COMMAND_ACK result name (ACCEPTED)
    attempts: int
    via: str  # COMMAND_LONG, or MISSION_SET_CURRENT for the legacy fallback


def run_command(live: LiveLink, action: str, seq: int | None, policy: RetryPolicy) -> CommandReply:
    """Run `action` (see `mission.link.actions`) on the vehicle; see the module docstring."""
    with live.command_lock:
        link = live.connected_link()
        tracker = live.tracker
        session = Session(
            link.router.channel(COMMAND_KINDS),
            live.vehicle.target_system,
            live.vehicle.target_component,
        )
        session.autopilot = tracker.autopilot_id
        commander = VehicleCommander(
            session, policy, kind=lambda: (tracker.autopilot_id, tracker.vehicle_type_id)
        )
        try:
            outcome = commander.run(action, seq)
        finally:
            commander.close()
    return CommandReply(
        command=action,
        mav_command=command_name(outcome.command),
        result=outcome.result_name,
        attempts=outcome.attempts,
        via=outcome.via,
    )
