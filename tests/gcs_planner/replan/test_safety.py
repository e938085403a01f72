"""When a re-plan stops the vehicle: within reach of a new zone before a new mission could take
over (hold first), and the deadline for a vehicle left flying (the take-over point the plan
assumes, or sooner the last moment it can still stop before the leg in danger)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from gcs_planner.replan.conflict import Conflict, Cylinder, RoutePoint
from gcs_planner.replan.safety import takeover_deadline_s, within_reach
from gcs_planner.replan.start import stopping_distance_m, turn_radius_m
from mission.link.replace import URGENT_RESEND_S

HERE = np.array([0.0, 0.0, 100.0])
ROUTE = [RoutePoint(seq, np.array([x, 0.0, 100.0])) for seq, x in
         ((1, 250.0), (2, 500.0), (3, 750.0), (4, 1000.0))]  # fmt: skip


def conflict_on(leg_index: int) -> Conflict:
    return Conflict(leg_index=leg_index, target_seq=leg_index + 1, threat_index=0,
                    clearance_m=-10.0)  # fmt: skip


def test_within_reach_is_the_flight_over_the_lead_time_plus_a_turn() -> None:
    reach_m = 15.0 * 0.5 * 10.0 + turn_radius_m(15.0)  # 75 m + 75 m
    near = Cylinder(reach_m - 1.0 + 100.0 + 2.0, 0.0, 100.0)
    far = Cylinder(reach_m + 1.0 + 100.0 + 2.0, 0.0, 100.0)
    assert within_reach(HERE, 15.0, 0.5, 10.0, [near], diameter_m=2.0)
    assert not within_reach(HERE, 15.0, 0.5, 10.0, [far], diameter_m=2.0)
    assert not within_reach(HERE, 15.0, 0.5, 10.0, [], diameter_m=2.0)


def test_the_deadline_is_the_lead_time_when_the_leg_in_danger_is_far() -> None:
    assert takeover_deadline_s(HERE, 15.0, ROUTE, 1, conflict_on(3), 0.6, 10.0) == 0.6


def test_the_deadline_leaves_time_to_stop_before_the_leg_in_danger() -> None:
    # the leg in danger (index 1) starts at the current item, 250 m ahead
    expected_s = (250.0 / 15.0 - stopping_distance_m(15.0) / 15.0 - URGENT_RESEND_S) / 10.0
    deadline_s = takeover_deadline_s(HERE, 15.0, ROUTE, 1, conflict_on(1), 5.0, 10.0)
    assert deadline_s == pytest.approx(expected_s)


@given(st.floats(min_value=0.6, max_value=30.0), st.floats(min_value=1.0, max_value=100.0),
       st.integers(min_value=1, max_value=4))  # fmt: skip
def test_at_the_deadline_the_vehicle_can_still_stop_short_of_the_leg_in_danger(
    speed_m_s: float, time_scale: float, leg_index: int
) -> None:
    deadline_s = takeover_deadline_s(HERE, speed_m_s, ROUTE, 1, conflict_on(leg_index), 1e3,
                                     time_scale)  # fmt: skip
    assert deadline_s >= 0.0
    flown_m = speed_m_s * time_scale * deadline_s + stopping_distance_m(speed_m_s)
    if deadline_s > 0.0:
        assert flown_m <= 250.0 * leg_index + 1e-6


def test_a_stopped_vehicle_gets_the_lead_time() -> None:
    assert takeover_deadline_s(HERE, 0.0, ROUTE, 1, conflict_on(1), 0.6, 10.0) == 0.6
