"""The remaining mission against new threats: flown legs from the vehicle, exact clearance."""

from __future__ import annotations

import itertools

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from gcs_planner.replan.conflict import (
    Cylinder,
    RoutePoint,
    first_conflict,
    inside_zone,
    leg_clearance_m,
    remaining_legs,
)

ROUTE = [
    RoutePoint(1, np.array([0.0, 0.0, 100.0])),
    RoutePoint(2, np.array([1000.0, 0.0, 100.0])),
    RoutePoint(3, np.array([1000.0, 1000.0, 100.0])),
    RoutePoint(4, np.array([0.0, 1000.0, 100.0])),
]
HERE = np.array([500.0, 0.0, 100.0])  # on the leg to seq 2


def test_the_remaining_legs_start_at_the_vehicle_and_skip_what_is_behind() -> None:
    polyline, seqs = remaining_legs(HERE, ROUTE, current_seq=2)
    assert seqs == [2, 3, 4]
    assert np.array_equal(polyline[0], HERE)
    assert np.array_equal(polyline[1], ROUTE[1].point_m)


def test_a_threat_behind_the_vehicle_is_no_conflict() -> None:
    assert first_conflict(HERE, ROUTE, 2, [Cylinder(200.0, 0.0, 50.0)], 2.0) is None


def test_the_first_leg_entering_a_zone_is_reported() -> None:
    ahead = Cylinder(800.0, 10.0, 50.0)
    later = Cylinder(1000.0, 500.0, 50.0)
    conflict = first_conflict(HERE, ROUTE, 2, [later, ahead], 2.0)
    assert conflict is not None and conflict.current_leg
    assert (conflict.target_seq, conflict.threat_index) == (2, 1)
    assert conflict.clearance_m == -52.0 + 10.0
    only_later = first_conflict(HERE, ROUTE, 2, [later], 2.0)
    assert only_later is not None and not only_later.current_leg
    assert (only_later.leg_index, only_later.target_seq) == (1, 3)


def test_a_leg_above_the_threat_top_is_clear_and_one_just_below_is_not() -> None:
    assert first_conflict(HERE, ROUTE, 2, [Cylinder(800.0, 0.0, 50.0, top_m=97.9)], 2.0) is None
    assert first_conflict(HERE, ROUTE, 2, [Cylinder(800.0, 0.0, 50.0, top_m=98.1)], 2.0)


def test_a_zone_that_only_grazes_past_the_leg_is_clear() -> None:
    beside = Cylinder(700.0, 52.0 + 0.01, 50.0)  # radius + diameter < distance
    assert first_conflict(HERE, ROUTE, 2, [beside], 2.0) is None


@given(
    st.floats(min_value=-500.0, max_value=1500.0),
    st.floats(min_value=-500.0, max_value=1500.0),
    st.floats(min_value=1.0, max_value=300.0),
)
def test_the_exact_clearance_is_never_above_the_sampled_one(x: float, y: float, r: float) -> None:
    threat = Cylinder(x, y, r)
    polyline, _ = remaining_legs(HERE, ROUTE, 2)
    exact = leg_clearance_m(polyline, [threat], 2.0)[:, 0]
    t = np.linspace(0.0, 1.0, 201)[:, None]
    for leg, (a, b) in enumerate(itertools.pairwise(polyline)):
        samples = a[:2] + t * (b[:2] - a[:2])
        sampled = np.hypot(samples[:, 0] - x, samples[:, 1] - y).min() - (r + 2.0)
        assert exact[leg] <= sampled + 1e-9
        assert exact[leg] >= sampled - np.hypot(*(b[:2] - a[:2])) / 200.0 - 1e-9


def test_inside_zone() -> None:
    threats = [Cylinder(0.0, 0.0, 10.0, top_m=50.0)]
    assert inside_zone(np.array([5.0, 0.0, 40.0]), threats, 2.0) == 0
    assert inside_zone(np.array([5.0, 0.0, 53.0]), threats, 2.0) is None
    assert inside_zone(np.array([12.5, 0.0, 40.0]), threats, 2.0) is None
