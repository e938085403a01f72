"""The in-flight replacement procedure against the flying mock over loopback UDP: ArduPilot is
held while its live mission is rewritten, then set to the first new item and resumed; PX4 swaps
the whole mission and flies on from the flagged item; a refused or unanswered upload leaves
the vehicle holding, its old mission stored, and says so."""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager

import pytest
from hypothesis import given
from hypothesis import strategies as st

from mission.items import Frame, MissionItem
from mission.link.messages import MissionResult
from mission.link.replace import (
    DEADLINE_HOLD,
    MIN_RESEND_S,
    URGENT_RESEND_S,
    HoldGuard,
    replace_mission,
    urgent_policy,
)
from mission.link.results import RetryPolicy
from mission.link.telemetry import VehicleState
from mission.link.vehicle_link import VehicleLink, open_vehicle_link
from mission.mock import MockAutopilot
from mission.mock.server import NO_ANSWER
from tests.mission.mock.flying import HOME, at, local, mission

SPEEDUP = 25.0
LEGS = [(0, 2500, 60)]
HOLD_MODES = {"BRAKE", "LOITER"}
FAST_LINK = RetryPolicy(timeout_s=0.4, item_timeout_s=0.1, retries=3)


@contextmanager
def flying(profile: str, latency_ms: float = 0.0) -> Iterator[tuple[MockAutopilot, VehicleLink]]:
    with (
        MockAutopilot("udpin:127.0.0.1:0", profile=profile, home=HOME, speedup=SPEEDUP,
                      latency_ms=latency_ms) as ap,
        open_vehicle_link(ap.connect_url, policy=FAST_LINK) as link,
    ):  # fmt: skip
        with link.mission_client() as client:
            client.upload(mission(LEGS, end="land", speed_m_s=15.0,
                                  home_item=profile == "ardupilot"))  # fmt: skip
        commander = link.commander()
        commander.arm()
        commander.start()
        commander.close()
        wait_for(link, lambda s: s.position is not None and local(
            s.position.lat_deg, s.position.lon_deg)[1] > 200)  # fmt: skip
        yield ap, link


def wait_for(link: VehicleLink, done: object, timeout_s: float = 20.0) -> VehicleState:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        state = link.state()
        if callable(done) and done(state):
            return state
        time.sleep(0.02)
    raise AssertionError(f"not done within {timeout_s} s: {link.state()}")


def detour(profile: str) -> tuple[list[MissionItem], int]:
    """A new mission flying north of the old line, AMSL, as the vehicle numbers it."""
    points = [(0, 600), (400, 1200), (0, 1800), (0, 2500)]
    items = [MissionItem.home(*HOME)] if profile == "ardupilot" else []
    items += [MissionItem.waypoint(*at(n, e), HOME[2] + 60, Frame.GLOBAL_INT) for n, e in points]
    items.append(MissionItem.land(*at(0, 2500), Frame.GLOBAL_INT))
    return [item.with_seq(seq) for seq, item in enumerate(items)], int(profile == "ardupilot")


def record_modes_at_store(ap: MockAutopilot) -> list[str]:
    """The vehicle's mode each time an upload completes (wraps the mock's hook)."""
    modes: list[str] = []
    stored = ap.vehicle.mission_stored

    def recording(mission_type: int, items: list[MissionItem]) -> None:
        modes.append(ap.vehicle.mode)
        stored(mission_type, items)

    ap.vehicle.mission_stored = recording  # type: ignore[method-assign]
    return modes


def test_ardupilot_holds_while_its_live_mission_is_rewritten() -> None:
    items, first = detour("ardupilot")
    with flying("ardupilot") as (ap, link):
        modes = record_modes_at_store(ap)
        outcome = replace_mission(link, items, first)
        state = wait_for(link, lambda s: s.mission.current_seq in (first, first + 1))
        stored = ap.mission()
    assert outcome.replaced and not outcome.held, outcome.reason
    assert outcome.steps == ["hold", "upload+verify", f"set_current {first}", "resume"]
    assert modes == ["BRAKE"]  # never flying while items change under it
    assert state.mode == "AUTO"
    assert [(i.command, i.x, i.y) for i in stored[1:]] == [(i.command, i.x, i.y) for i in items[1:]]
    assert outcome.uploaded_at_s is not None and outcome.active_at_s is not None
    assert outcome.uploaded_at_s <= outcome.active_at_s


def test_px4_swaps_the_mission_and_flies_on_from_the_flagged_item() -> None:
    items, first = detour("px4")
    with flying("px4") as (ap, link):
        modes = record_modes_at_store(ap)
        outcome = replace_mission(link, items, first)
        state = wait_for(link, lambda s: s.mission.current_seq == first)
        stored = ap.mission()
    assert outcome.replaced and outcome.steps == ["upload+verify"]
    assert modes == ["MISSION"] and state.mode == "MISSION"
    assert [item.current for item in stored] == [1, 0, 0, 0, 0]
    assert outcome.active_at_s == outcome.uploaded_at_s


def test_px4_holds_first_when_its_current_leg_is_in_danger() -> None:
    items, first = detour("px4")
    with flying("px4") as (ap, link):
        modes = record_modes_at_store(ap)
        outcome = replace_mission(link, items, first, hold_first=True)
        state = wait_for(link, lambda s: s.mode == "MISSION" and s.mission.current_seq == first)
    assert outcome.replaced and outcome.steps == ["hold", "upload+verify", "resume"]
    assert modes == ["LOITER"] and state.mission.current_seq == first


@pytest.mark.parametrize("profile", ["ardupilot", "px4"])
@pytest.mark.parametrize("refusal", [MissionResult.DENIED, NO_ANSWER], ids=["refused", "silent"])
def test_a_failed_upload_leaves_the_vehicle_in_hold_and_says_so(profile: str, refusal: int) -> None:
    items, first = detour(profile)
    with flying(profile) as (ap, link):
        before = ap.mission()
        ap.server.reject = refusal
        outcome = replace_mission(link, items, first)
        state = wait_for(link, lambda s: s.mode in HOLD_MODES, timeout_s=3)
        mode = ap.vehicle.mode
        body = ap.vehicle.sim.body
        here = (body.lat_deg, body.lon_deg)
        time.sleep(0.3)
        still = (ap.vehicle.sim.body.lat_deg, ap.vehicle.sim.body.lon_deg)
        after = ap.mission()
    assert not outcome.replaced and outcome.held
    assert outcome.reason.startswith("upload failed") and "left in hold" in outcome.reason
    assert outcome.steps[-1] == "hold" and "upload+verify" not in outcome.steps
    assert state.mode in HOLD_MODES and mode in HOLD_MODES and still == here
    assert after == before  # nothing of the new mission is flown
    assert outcome.active_at_s is None


def test_urgent_commands_are_resent_on_a_short_vehicle_time_timer() -> None:
    policy = RetryPolicy(timeout_s=1.5, retries=3)
    assert urgent_policy(policy).timeout_s == URGENT_RESEND_S  # a real vehicle
    assert urgent_policy(policy, time_scale=5.0).timeout_s == pytest.approx(URGENT_RESEND_S / 5)
    assert urgent_policy(policy, time_scale=1000.0).timeout_s == MIN_RESEND_S  # a fast mock
    quick = RetryPolicy(timeout_s=0.1, retries=2)  # already quicker: left as it is
    assert urgent_policy(quick) == quick
    with pytest.raises(ValueError, match="time_scale"):
        urgent_policy(policy, time_scale=0.0)


@given(st.floats(min_value=0.01, max_value=20.0), st.integers(min_value=0, max_value=10),
       st.floats(min_value=0.1, max_value=500.0))  # fmt: skip
def test_urgent_commands_keep_the_policy_time_budget(
    timeout_s: float, retries: int, time_scale: float
) -> None:
    policy = RetryPolicy(timeout_s=timeout_s, retries=retries)
    urgent = urgent_policy(policy, time_scale)
    budget_s = timeout_s * (retries + 1)
    assert urgent.timeout_s <= timeout_s
    assert urgent.timeout_s >= min(timeout_s, MIN_RESEND_S)
    assert budget_s - 1e-9 <= urgent.timeout_s * (urgent.retries + 1) < budget_s + urgent.timeout_s
    assert urgent.item_timeout_s == policy.item_timeout_s


def test_a_guard_holds_the_vehicle_at_its_deadline_unless_stopped_first() -> None:
    with flying("px4") as (ap, link):
        early = HoldGuard(link, time.monotonic() + 30.0, SPEEDUP)
        assert not early.stop() and not early.fired
        assert ap.vehicle.mode == "MISSION"
        guard = HoldGuard(link, time.monotonic() + 0.05, SPEEDUP)
        state = wait_for(link, lambda s: s.mode in HOLD_MODES, timeout_s=3)
        assert guard.stop() and guard.fired and guard.held
    assert state.mode in HOLD_MODES


def test_px4_is_held_at_the_deadline_while_its_upload_runs_late_then_resumed() -> None:
    items, first = detour("px4")
    with flying("px4", latency_ms=40.0) as (ap, link):  # 80 ms a round trip: a slow upload
        modes = record_modes_at_store(ap)
        guard = HoldGuard(link, time.monotonic(), SPEEDUP)  # the deadline is now
        outcome = replace_mission(link, items, first, time_scale=SPEEDUP, guard=guard)
        mode, seq = ap.vehicle.mode, ap.vehicle.sim.current_seq  # the tracked mode lags 1 s
    assert outcome.replaced and not outcome.held, outcome.reason
    assert outcome.steps == [DEADLINE_HOLD, "upload+verify", "resume"]
    assert modes == ["LOITER"]  # held before the new mission was swapped in
    assert (mode, seq) == ("MISSION", first)


@pytest.mark.parametrize("profile", ["ardupilot", "px4"])
def test_an_upload_that_beats_the_deadline_never_triggers_the_guard(profile: str) -> None:
    items, first = detour(profile)
    with flying(profile) as (_, link):
        guard = HoldGuard(link, time.monotonic() + 30.0, SPEEDUP)
        outcome = replace_mission(link, items, first, time_scale=SPEEDUP, guard=guard)
    expected = {"ardupilot": ["hold", "upload+verify", f"set_current {first}", "resume"],
                "px4": ["upload+verify"]}  # fmt: skip
    assert outcome.replaced and outcome.steps == expected[profile] and not guard.fired
