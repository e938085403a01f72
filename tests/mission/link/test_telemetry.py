"""The vehicle-state tracker: what each message changes, the heartbeat timeout, mode names."""

from __future__ import annotations

import json

import pytest
from hypothesis import given
from hypothesis import strategies as st

from mission.link.messages import (
    MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
    MAV_MODE_FLAG_SAFETY_ARMED,
    UINT16_MAX,
    FenceStatus,
    GlobalPositionInt,
    Heartbeat,
    MavAutopilot,
    MavType,
    MissionCurrent,
    MissionItemReached,
    SysStatus,
)
from mission.link.modes import ARDUCOPTER, PX4, ModeTable, mode_name, px4_custom_mode
from mission.link.telemetry import HEARTBEAT_TIMEOUT_S, VehicleTracker

VEHICLE = {"src_system": 1, "src_component": 1}


class FakeClock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def copter_heartbeat(custom_mode: int, armed: bool = False, **src: int) -> Heartbeat:
    base = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
    return Heartbeat(
        type=MavType.QUADROTOR,
        autopilot=MavAutopilot.ARDUPILOTMEGA,
        base_mode=base,
        custom_mode=custom_mode,
        **(src or VEHICLE),
    )


def test_connected_means_a_heartbeat_within_three_seconds() -> None:
    clock = FakeClock()
    tracker = VehicleTracker(clock=clock)
    assert not tracker.state().connected and tracker.state().last_heartbeat_s is None
    tracker.update(copter_heartbeat(3, armed=True))
    clock.now += HEARTBEAT_TIMEOUT_S - 0.1
    state = tracker.state()
    assert state.connected
    assert state.last_heartbeat_s == pytest.approx(HEARTBEAT_TIMEOUT_S - 0.1)
    clock.now += 0.2
    assert not tracker.state().connected


def test_heartbeat_gives_autopilot_type_arming_and_the_arducopter_mode_name() -> None:
    tracker = VehicleTracker(clock=FakeClock())
    tracker.update(copter_heartbeat(17, armed=True))
    state = tracker.state()
    assert (state.autopilot, state.vehicle_type) == ("ardupilotmega", "quadrotor")
    assert state.armed is True and state.mode == "BRAKE"
    tracker.update(copter_heartbeat(6, armed=False))
    assert (tracker.state().armed, tracker.state().mode) == (False, "RTL")


def test_px4_modes_come_from_main_and_sub_mode() -> None:
    tracker = VehicleTracker(clock=FakeClock())
    hb = Heartbeat(
        type=MavType.QUADROTOR,
        autopilot=MavAutopilot.PX4,
        custom_mode=px4_custom_mode(4, 4),
        **VEHICLE,
    )
    tracker.update(hb)
    assert tracker.state().mode == "MISSION"
    assert mode_name(MavAutopilot.PX4, None, px4_custom_mode(4, 3)) == "LOITER"
    assert mode_name(MavAutopilot.PX4, None, px4_custom_mode(3)) == "POSCTL"
    assert mode_name(MavAutopilot.PX4, None, px4_custom_mode(4, 42)) == "PX4_4_42"


def test_other_systems_components_and_non_autopilots_are_ignored() -> None:
    tracker = VehicleTracker(clock=FakeClock())
    tracker.update(copter_heartbeat(3, src_system=2, src_component=1))
    tracker.update(copter_heartbeat(3, src_system=1, src_component=154))  # a gimbal
    tracker.update(Heartbeat(autopilot=MavAutopilot.INVALID, src_system=1, src_component=1))
    tracker.update(GlobalPositionInt(lat=1, lon=2, src_system=2, src_component=1))
    state = tracker.state()
    assert state.mode is None and state.position is None and not state.connected


def test_position_velocity_heading_mission_battery_fence() -> None:
    tracker = VehicleTracker(clock=FakeClock())
    tracker.update(
        GlobalPositionInt(
            lat=-353_632_620,
            lon=1_491_652_370,
            alt=624_090,
            relative_alt=40_000,
            vx=1200,
            vy=-500,
            vz=-150,
            hdg=9000,
            **VEHICLE,
        )
    )
    tracker.update(MissionCurrent(seq=3, total=7, mission_state=3, mission_mode=1, **VEHICLE))
    tracker.update(MissionItemReached(seq=2, **VEHICLE))
    tracker.update(SysStatus(voltage_battery=15_800, battery_remaining=72, **VEHICLE))
    tracker.update(FenceStatus(breach_status=1, breach_count=2, breach_type=3, **VEHICLE))
    state = tracker.state()
    assert state.position is not None and state.velocity_m_s is not None
    assert (state.position.lat_deg, state.position.lon_deg) == (-35.363262, 149.165237)
    assert (state.position.alt_amsl_m, state.position.alt_rel_m) == (624.09, 40.0)
    assert (state.velocity_m_s.north, state.velocity_m_s.east, state.velocity_m_s.down) == (
        12.0,
        -5.0,
        -1.5,
    )
    assert state.heading_deg == 90.0
    assert (state.mission.current_seq, state.mission.total, state.mission.state) == (3, 7, "active")
    assert state.last_reached_seq == 2
    assert (state.battery.voltage_v, state.battery.remaining_pct) == (15.8, 72)
    assert state.fence.breached and state.fence.breach_count == 2
    json.dumps(state.to_dict())  # a JSON line for `monitor --json`


def test_mission_current_without_extensions_and_unknowns() -> None:
    tracker = VehicleTracker(clock=FakeClock())
    tracker.update(MissionCurrent(seq=5, **VEHICLE))  # a vehicle without the extensions
    assert (tracker.state().mission.total, tracker.state().mission.state) == (None, "unknown")
    tracker.update(MissionCurrent(seq=0, total=UINT16_MAX, mission_state=1, **VEHICLE))
    assert (tracker.state().mission.total, tracker.state().mission.state) == (0, "no_mission")
    tracker.update(SysStatus(**VEHICLE))  # voltage and remaining unknown
    assert tracker.state().battery.voltage_v is None
    assert tracker.state().battery.remaining_pct is None
    tracker.update(GlobalPositionInt(hdg=UINT16_MAX, **VEHICLE))
    assert tracker.state().heading_deg is None


@given(st.sampled_from([ARDUCOPTER, PX4]), st.data())
def test_mode_numbers_and_names_and_set_mode_params_agree(
    table: ModeTable, data: st.DataObject
) -> None:
    name = data.draw(st.sampled_from(table.names))
    number = table.number(name)
    assert table.name(number) == name
    param2, param3 = table.set_mode_params(name)
    assert table.from_set_mode_params(param2, param3) == number


def test_the_position_fix_carries_the_time_the_position_arrived() -> None:
    clock = FakeClock()
    tracker = VehicleTracker(clock=clock)
    assert tracker.position_fix()[1] is None
    assert not tracker.wait_position(None, timeout_s=0.01)
    tracker.update(GlobalPositionInt(lat=-353632620, lon=1491652370, alt=600_000, **VEHICLE))
    state, at_s = tracker.position_fix()
    assert state.position is not None and at_s == clock.now
    assert tracker.wait_position(None, timeout_s=0.01)
    assert not tracker.wait_position(at_s, timeout_s=0.01)  # nothing newer
    clock.now += 0.5
    tracker.update(GlobalPositionInt(lat=-353632620, lon=1491652380, alt=600_000, **VEHICLE))
    assert tracker.wait_position(at_s, timeout_s=0.01)
    assert tracker.position_fix()[1] == at_s + 0.5
