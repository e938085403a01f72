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

A replacement is urgent: its hold, set-current and resume commands are re-sent on a short
timer (`urgent_policy`: every `URGENT_RESEND_S` of vehicle time, so a lost command costs a few
metres of flight rather than a full command timeout), within the link policy's whole time
budget. A `HoldGuard` holds the vehicle from a timer thread at a deadline (where the re-plan
assumed the new mission would have taken over) unless the replacement got there first: an
upload slowed by a lossy link never lets the vehicle fly past its take-over point on the old
mission.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

from mission.items import MissionItem
from mission.link.errors import MissionLinkError
from mission.link.messages import MavAutopilot
from mission.link.results import RetryPolicy
from mission.link.vehicle_link import VehicleLink

Clock = Callable[[], float]
URGENT_RESEND_S = 0.25  # vehicle seconds between sends of an unanswered urgent command
MIN_RESEND_S = 0.02  # wall seconds: never faster (a fast mock's scaled timer would flood)
DEADLINE_HOLD = "hold (deadline)"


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


def urgent_policy(policy: RetryPolicy, time_scale: float = 1.0) -> RetryPolicy:
    """`policy` with commands re-sent every `URGENT_RESEND_S` of vehicle time (`time_scale`
    vehicle seconds per wall second; at least `MIN_RESEND_S`, at most `policy.timeout_s` wall
    seconds apart), and as many re-sends as keep the policy's whole time budget. Only for
    commands that are harmless to repeat (hold, set current, resume, the infeasible policy)."""
    if not time_scale > 0:
        raise ValueError(f"time_scale must be > 0, got {time_scale}")
    timeout_s = min(policy.timeout_s, max(MIN_RESEND_S, URGENT_RESEND_S / time_scale))
    budget_s = policy.timeout_s * (policy.retries + 1)
    retries = max(policy.retries, math.ceil(budget_s / timeout_s - 1e-9) - 1)
    return replace(policy, timeout_s=timeout_s, retries=retries)


def hold(link: VehicleLink, outcome: ReplaceOutcome, time_scale: float = 1.0) -> bool:
    """Put the vehicle in hold (on the urgent timer); False (with the reason) when it refused
    or did not answer."""
    commander = link.commander(urgent_policy(link.policy, time_scale))
    try:
        commander.run("hold")
    except MissionLinkError as exc:
        outcome.reason = _joined(outcome.reason, f"hold failed: {exc}")
        return False
    finally:
        commander.close()
    outcome.steps.append("hold")
    return True


class HoldGuard:
    """Holds the vehicle from a timer thread at clock time `at_s` (at once when that is past)
    unless `stop()`ped first. `fired`: the hold was sent; `held`: the vehicle confirmed it."""

    def __init__(
        self, link: VehicleLink, at_s: float, time_scale: float = 1.0, clock: Clock = time.monotonic
    ) -> None:
        self._link, self._time_scale = link, time_scale
        self.fired = self.held = False
        self.reason = ""
        self._timer = threading.Timer(max(0.0, at_s - clock()), self._hold)
        self._timer.daemon = True
        self._timer.start()

    def _hold(self) -> None:
        self.fired = True
        outcome = ReplaceOutcome(profile="")
        self.held = hold(self._link, outcome, self._time_scale)
        self.reason = outcome.reason

    def stop(self) -> bool:
        """Stop the timer (a hold under way is waited for); whether the hold was sent."""
        self._timer.cancel()
        self._timer.join()
        return self.fired


def replace_mission(
    link: VehicleLink,
    items: Sequence[MissionItem],
    first_seq: int,
    hold_first: bool = False,
    already_held: bool = False,
    clock: Clock = time.monotonic,
    time_scale: float = 1.0,
    guard: HoldGuard | None = None,
) -> ReplaceOutcome:
    """Replace the vehicle's mission by `items` (numbered as the vehicle numbers them) and
    fly it from `first_seq`. `already_held`: the caller held the vehicle before. `guard`: a
    running `HoldGuard`, stopped once the vehicle holds or the new mission is active (a hold
    it sent counts as held: the mission is then resumed). `time_scale`: vehicle seconds per
    wall second, for the urgent command timer."""
    profile = profile_of(link)
    outcome = ReplaceOutcome(profile)
    if already_held:
        outcome.steps.append("hold")
    held = paused = already_held  # held: confirmed; paused: a hold was sent (resume after)
    must_hold = not already_held and (profile == "ardupilot" or hold_first)
    if guard is not None and (already_held or must_hold):
        fired, confirmed = _guard_stopped(guard, outcome)
        held, paused, guard = held or confirmed, paused or fired, None
    if must_hold and not held:
        if not hold(link, outcome, time_scale):
            return _failed(link, outcome, held=False, time_scale=time_scale)
        held = paused = True
    wire = [_flagged(item, profile == "px4" and item.seq == first_seq) for item in items]
    try:
        with link.mission_client() as client:
            client.upload(wire)
    except MissionLinkError as exc:
        outcome.reason = f"upload failed: {exc}"
        held = (guard is not None and _guard_stopped(guard, outcome)[1]) or held
        return _failed(link, outcome, held, time_scale)
    outcome.uploaded_at_s = clock()
    if guard is not None:  # its hold may have gone out while the upload ran late
        fired, confirmed = _guard_stopped(guard, outcome)
        held, paused = held or confirmed, paused or fired
    outcome.steps.append("upload+verify")
    if profile == "px4" and not paused:
        outcome.replaced, outcome.active_at_s = True, outcome.uploaded_at_s
        return outcome
    commander = link.commander(urgent_policy(link.policy, time_scale))
    try:
        if profile == "ardupilot":
            commander.run("set_current", first_seq)
            outcome.steps.append(f"set_current {first_seq}")
        commander.run("resume")
        outcome.steps.append("resume")
    except MissionLinkError as exc:
        outcome.reason = f"activating the new mission failed: {exc}"
        return _failed(link, outcome, held, time_scale)
    finally:
        commander.close()
    outcome.replaced, outcome.active_at_s = True, clock()
    return outcome


def _guard_stopped(guard: HoldGuard, outcome: ReplaceOutcome) -> tuple[bool, bool]:
    """Stop `guard`: (whether it sent its hold, whether the vehicle confirmed it); a sent
    hold is recorded as a step."""
    if not guard.stop():
        return False, False
    outcome.steps.append(DEADLINE_HOLD)
    if not guard.held:
        outcome.reason = _joined(outcome.reason, f"deadline {guard.reason}")
    return True, guard.held


def _flagged(item: MissionItem, current: bool) -> MissionItem:
    return replace(item, current=1 if current else 0)


def _failed(
    link: VehicleLink, outcome: ReplaceOutcome, held: bool, time_scale: float = 1.0
) -> ReplaceOutcome:
    """After a failure the vehicle holds (held again: a failed transfer may have changed
    its mode or mission), and the outcome says whether it does."""
    outcome.held = hold(link, outcome, time_scale) or held
    if outcome.held:
        outcome.reason = _joined(outcome.reason, "the vehicle is left in hold")
    else:
        outcome.reason = _joined(outcome.reason, "the vehicle could not be put in hold")
    return outcome


def _joined(first: str, second: str) -> str:
    return f"{first}; {second}" if first else second
