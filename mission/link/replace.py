"""Replacing the mission a vehicle flies, safely on each autopilot (see mission/README.md,
"Replacing a mission in flight").

- ArduPilot writes an upload into the live mission item by item while the vehicle keeps its
  current index, so during the transfer it could fly a mix of old and new items. The vehicle
  is put in hold first (BRAKE/LOITER), the new mission uploaded and read back, the first new
  item made current, and the mission resumed.
- PX4 swaps a completed upload in whole and flies on from the item flagged `current`: the
  mission is uploaded with its first new item flagged (and read back). When the leg it flies
  now enters the danger (`hold_first`), it is held first and resumed after the upload.

Whatever fails (refused upload, a silent vehicle, a read-back that differs, a refused mode or
current item), the vehicle is left in hold and the outcome says so: it never flies a partial
or unverified mission.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

from mission.items import MissionItem
from mission.link.errors import MissionLinkError
from mission.link.messages import MavAutopilot
from mission.link.vehicle_link import VehicleLink

Clock = Callable[[], float]


@dataclass
class ReplaceOutcome:
    """`replaced`: the new mission is on board, verified and flown from `first_seq`.
    `held`: the vehicle was left in hold (after a failure). `steps` lists what was done in
    order; `uploaded_at_s` / `active_at_s` are clock times (None when it did not happen)."""

    profile: str
    replaced: bool = False
    held: bool = False
    reason: str = ""
    steps: list[str] = field(default_factory=list)
    uploaded_at_s: float | None = None
    active_at_s: float | None = None


def profile_of(link: VehicleLink) -> str:
    """'ardupilot' or 'px4' from the vehicle's heartbeat; ValueError for anything else."""
    autopilot = link.tracker.autopilot_id
    if autopilot == MavAutopilot.ARDUPILOTMEGA:
        return "ardupilot"
    if autopilot == MavAutopilot.PX4:
        return "px4"
    raise ValueError(f"in-flight replacement supports ArduPilot and PX4, not autopilot {autopilot}")


def hold(link: VehicleLink, outcome: ReplaceOutcome) -> bool:
    """Put the vehicle in hold; False (with the reason) when it refused or did not answer."""
    commander = link.commander()
    try:
        commander.run("hold")
    except MissionLinkError as exc:
        outcome.reason = _joined(outcome.reason, f"hold failed: {exc}")
        return False
    finally:
        commander.close()
    outcome.steps.append("hold")
    return True


def replace_mission(
    link: VehicleLink,
    items: Sequence[MissionItem],
    first_seq: int,
    hold_first: bool = False,
    already_held: bool = False,
    clock: Clock = time.monotonic,
) -> ReplaceOutcome:
    """Replace the vehicle's mission by `items` (numbered as the vehicle numbers them) and
    fly it from `first_seq`. `already_held`: the caller held the vehicle before."""
    profile = profile_of(link)
    outcome = ReplaceOutcome(profile)
    if already_held:
        outcome.steps.append("hold")
    held = already_held
    if not held and (profile == "ardupilot" or hold_first):
        if not hold(link, outcome):
            return _failed(link, outcome, held=False)
        held = True
    wire = [_flagged(item, profile == "px4" and item.seq == first_seq) for item in items]
    try:
        with link.mission_client() as client:
            client.upload(wire)
    except MissionLinkError as exc:
        outcome.reason = f"upload failed: {exc}"
        return _failed(link, outcome, held)
    outcome.uploaded_at_s = clock()
    outcome.steps.append("upload+verify")
    if profile == "px4" and not held:
        outcome.replaced, outcome.active_at_s = True, outcome.uploaded_at_s
        return outcome
    commander = link.commander()
    try:
        if profile == "ardupilot":
            commander.run("set_current", first_seq)
            outcome.steps.append(f"set_current {first_seq}")
        commander.run("resume")
        outcome.steps.append("resume")
    except MissionLinkError as exc:
        outcome.reason = f"activating the new mission failed: {exc}"
        return _failed(link, outcome, held)
    finally:
        commander.close()
    outcome.replaced, outcome.active_at_s = True, clock()
    return outcome


def _flagged(item: MissionItem, current: bool) -> MissionItem:
    return replace(item, current=1 if current else 0)


def _failed(link: VehicleLink, outcome: ReplaceOutcome, held: bool) -> ReplaceOutcome:
    """After a failure the vehicle holds (held again: a failed transfer may have changed
    its mode or mission), and the outcome says whether it does."""
    outcome.held = hold(link, outcome) or held
    if outcome.held:
        outcome.reason = _joined(outcome.reason, "the vehicle is left in hold")
    else:
        outcome.reason = _joined(outcome.reason, "the vehicle could not be put in hold")
    return outcome


def _joined(first: str, second: str) -> str:
    return f"{first}; {second}" if first else second
