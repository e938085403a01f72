"""The I/O-free flight simulator: take-off, legs, acceptance, speed, RTL/LAND, hold/resume,
set current, and a mission replaced in flight the ArduPilot way and the PX4 way."""

from __future__ import annotations

import dataclasses
import math

from hypothesis import given, settings
from hypothesis import strategies as st

from mission.items import MissionItem
from mission.mock.flight import Activity, FlightConfig, FlightSimulator
from mission.mock.kinematics import distance_m
from tests.mission.mock.flying import HOME, at, mission, off_route_m

ARDUPILOT = FlightConfig()
PX4 = FlightConfig(first_seq=0, live_mission=False, rtl_alt_m=60.0)


def fly(
    sim: FlightSimulator, max_s: float = 3000.0, until_seq: int | None = None
) -> list[tuple[float, float, float]]:
    """Step until the mission is over (or `until_seq` is current); the track (lat, lon, alt)."""
    track = []
    while sim.t_s < max_s:
        sim.step(0.1)
        track.append((sim.body.lat_deg, sim.body.lon_deg, sim.body.alt_amsl_m))
        if until_seq is not None and sim.current_seq >= until_seq:
            break
        if sim.complete and (sim.landed or sim.activity == Activity.IDLE):
            break
    return track


def reached(sim: FlightSimulator) -> list[int]:
    return [e.seq for e in sim.drain_events() if e.kind == "reached" and e.seq is not None]


def test_takeoff_legs_and_rtl_end_landed_at_home() -> None:
    items = mission([(800, 0, 40), (800, 600, 60), (0, 600, 50)])
    sim = FlightSimulator(HOME, lambda: items, ARDUPILOT)
    sim.start_mission()
    climb = fly(sim, until_seq=2)
    assert max(distance_m(lat, lon, *HOME[:2]) for lat, lon, _ in climb) < 0.01  # vertical
    assert abs(climb[-1][2] - (HOME[2] + 30)) < 0.01
    track = fly(sim)
    assert sim.complete and sim.landed
    assert distance_m(sim.body.lat_deg, sim.body.lon_deg, *HOME[:2]) < 0.01
    assert sim.body.alt_amsl_m == HOME[2]
    route = [HOME[:2], at(800, 0), at(800, 600), at(0, 600), HOME[:2]]
    assert off_route_m([(lat, lon) for lat, lon, _ in track], route) < 2.5  # within acceptance
    assert reached(sim) == [1, 2, 3, 4, 5]
    assert max(alt for _, _, alt in track) <= HOME[2] + 60 + 1e-6


def test_land_item_lands_on_its_point() -> None:
    items = mission([(500, 500, 40)], end="land")
    sim = FlightSimulator(HOME, lambda: items, ARDUPILOT)
    sim.start_mission()
    fly(sim)
    assert sim.complete and sim.landed
    assert distance_m(sim.body.lat_deg, sim.body.lon_deg, *at(500, 500)) < 2.5
    assert sim.body.alt_amsl_m == HOME[2]


def ground_speed(sim: FlightSimulator) -> float:
    return math.hypot(sim.body.north_m_s, sim.body.east_m_s)


def test_legs_are_flown_at_the_last_change_speed_else_the_cruise_speed() -> None:
    slow = FlightSimulator(HOME, lambda: mission([(3000, 0, 30)]), FlightConfig(cruise_m_s=9.0))
    slow.start_mission()
    fly(slow, until_seq=2)
    slow.advance(20.0)
    assert abs(ground_speed(slow) - 9.0) < 1e-6
    items = mission([(3000, 0, 30)], speed_m_s=21.0)
    fast = FlightSimulator(HOME, lambda: items, FlightConfig(cruise_m_s=9.0))
    fast.start_mission()
    fly(fast, until_seq=3)
    fast.advance(20.0)
    assert abs(ground_speed(fast) - 21.0) < 1e-6


def test_acceptance_radius_of_the_item_is_honoured() -> None:
    items = mission([(400, 0, 30), (400, 400, 30)])
    items[2] = dataclasses.replace(items[2], param2=40.0)
    sim = FlightSimulator(HOME, lambda: items, ARDUPILOT)
    sim.start_mission()
    fly(sim, until_seq=3)
    assert 39.0 < distance_m(sim.body.lat_deg, sim.body.lon_deg, *at(400, 0)) <= 40.0 + 1e-6


def test_hold_hovers_resume_goes_on_and_set_current_retargets() -> None:
    items = mission([(1000, 0, 30), (1000, 1000, 30), (0, 1000, 30)])
    sim = FlightSimulator(HOME, lambda: items, ARDUPILOT)
    sim.start_mission()
    fly(sim, until_seq=2)
    sim.advance(30.0)
    sim.hold()
    where = (sim.body.lat_deg, sim.body.lon_deg)
    sim.advance(60.0)
    assert (sim.body.lat_deg, sim.body.lon_deg) == where and ground_speed(sim) == 0.0
    assert sim.current_seq == 2
    sim.resume()
    fly(sim, until_seq=3)
    assert distance_m(sim.body.lat_deg, sim.body.lon_deg, *at(1000, 0)) < 2.5
    sim.set_current(4)
    reached(sim)
    fly(sim, until_seq=5)
    assert reached(sim) == [4]  # went straight to seq 4, skipping 3
    assert distance_m(sim.body.lat_deg, sim.body.lon_deg, *at(0, 1000)) < 2.5


def test_rtl_and_land_commands_end_on_the_ground() -> None:
    items = mission([(1000, 0, 30)])
    sim = FlightSimulator(HOME, lambda: items, ARDUPILOT)
    sim.start_mission()
    fly(sim, until_seq=2)
    sim.advance(40.0)
    sim.rtl()
    sim.advance(600.0)
    assert sim.landed and distance_m(sim.body.lat_deg, sim.body.lon_deg, *HOME[:2]) < 0.01
    sim.start_mission()
    fly(sim, until_seq=2)
    sim.advance(40.0)
    where = (sim.body.lat_deg, sim.body.lon_deg)
    sim.land()
    sim.advance(600.0)
    assert sim.landed and distance_m(sim.body.lat_deg, sim.body.lon_deg, *where) < 0.01


def test_ardupilot_flies_items_rewritten_in_place_and_ends_after_a_shortened_mission() -> None:
    items = mission([(1000, 0, 30), (1000, 1000, 30), (0, 1000, 30)])
    sim = FlightSimulator(HOME, lambda: items, ARDUPILOT)
    sim.start_mission()
    fly(sim, until_seq=3)  # flying to seq 3
    items[3] = MissionItem.waypoint(*at(2000, 0), 30, items[3].frame).with_seq(3)
    fly(sim, until_seq=4)
    assert distance_m(sim.body.lat_deg, sim.body.lon_deg, *at(2000, 0)) < 2.5
    del items[4:]  # MISSION_COUNT(4) truncates while seq 4 is current
    fly(sim)
    assert sim.complete and not sim.landed  # the current leg was finished, then the end
    assert distance_m(sim.body.lat_deg, sim.body.lon_deg, *at(0, 1000)) < 2.5


def test_px4_takes_the_flagged_item_or_keeps_the_index_clamped() -> None:
    old = mission([(1000, 0, 30), (1000, 1000, 30), (0, 1000, 30)], home_item=False)
    stored = list(old)
    sim = FlightSimulator(HOME, lambda: stored, PX4)
    sim.start_mission()
    fly(sim, until_seq=2)
    new = mission([(0, -500, 30), (500, -500, 30)], home_item=False)  # 4 items
    stored[:] = new
    sim.mission_replaced(new)
    assert sim.current_seq == 2  # kept
    flagged = [dataclasses.replace(i, current=int(i.seq == 1)) for i in new]
    stored[:] = flagged
    sim.mission_replaced(flagged)
    assert sim.current_seq == 1
    stored[:] = new[:2]
    sim.current_seq = 3
    sim.mission_replaced(new[:2])
    assert sim.current_seq == 1  # clamped to the new count


def test_px4_takes_off_by_itself_for_a_mission_without_takeoff() -> None:
    items = [MissionItem.waypoint(*at(300, 0), 50, 6).with_seq(0)]
    sim = FlightSimulator(HOME, lambda: items, PX4)
    sim.start_mission()
    climb = fly(sim, until_seq=1)
    first_away = next(
        i for i, (lat, lon, _) in enumerate(climb) if distance_m(lat, lon, *HOME[:2]) > 0.01
    )
    assert abs(climb[first_away - 1][2] - (HOME[2] + 50)) < 0.01  # climbed before leaving


def test_do_jump_repeats_its_target_the_given_number_of_times() -> None:
    items = mission([(200, 0, 30), (200, 200, 30)], end="none")
    jump = MissionItem(seq=4, frame=2, command=177, param1=2.0, param2=2.0)
    items = [*items, jump]
    sim = FlightSimulator(HOME, lambda: items, ARDUPILOT)
    sim.start_mission()
    fly(sim)
    assert sim.complete
    assert reached(sim) == [1, 2, 3, 2, 3, 2, 3, 4]


@settings(max_examples=20, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(-800, 800), st.floats(-800, 800), st.floats(10, 120)),
        min_size=1,
        max_size=5,
    ),
    st.sampled_from([ARDUPILOT, PX4]),
)
def test_any_mission_is_flown_in_order_along_its_legs(
    points: list[tuple[float, float, float]], config: FlightConfig
) -> None:
    items = mission(points, home_item=config.first_seq == 1)
    sim = FlightSimulator(HOME, lambda: items, config)
    sim.start_mission()
    track = fly(sim, max_s=20_000.0)
    assert sim.complete and sim.landed
    assert reached(sim) == list(range(config.first_seq, len(items)))
    climb = max(config.rtl_alt_m, 30.0, max(alt for *_, alt in points))
    route = [HOME[:2], *[at(n, e) for n, e, _ in points], HOME[:2]]
    assert off_route_m([(lat, lon) for lat, lon, _ in track[::10]], route) < 2.5
    assert max(alt for *_, alt in track) <= HOME[2] + climb + 1e-3  # z is a float32
