"""Where the new path starts: projected along the velocity, clamped into the AGL band, with a
lead-in leg along the heading that never points back."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from gcs_planner.replan.start import project_start, turn_angle_deg, turn_radius_m

BAND = (30.0, 120.0)


def ground(x_m: float, y_m: float) -> float:
    return 500.0 + 0.05 * x_m - 0.02 * y_m  # a tilted plane


speeds = st.floats(min_value=0.6, max_value=30.0)
angles = st.floats(min_value=-math.pi, max_value=math.pi)
leads = st.floats(min_value=0.0, max_value=10.0)
alts = st.floats(min_value=400.0, max_value=800.0)


@given(speeds, angles, leads, alts)
def test_the_start_is_ahead_along_the_velocity_and_inside_the_band(
    speed: float, angle: float, lead_s: float, alt: float
) -> None:
    velocity = (speed * math.sin(angle), speed * math.cos(angle))  # east, north
    here = np.array([1000.0, 2000.0, alt])
    start = project_start(here, velocity, lead_s, ground, BAND)
    travelled = start.takeover_m[:2] - here[:2]
    assert np.hypot(*travelled) == pytest.approx(speed * lead_s, abs=1e-6)
    lead_in = start.planner_start_m[:2] - start.takeover_m[:2]
    assert np.hypot(*lead_in) == pytest.approx(turn_radius_m(speed), rel=1e-9)
    for leg in (travelled, lead_in):  # both along the heading: no turning back
        # (a leg under a millimetre is the difference of two km-sized coordinates: its
        # direction is rounding noise)
        if np.hypot(*leg) > 1e-3:
            assert turn_angle_deg(start.heading_deg, np.zeros(2), leg) < 1e-6
    for point in (start.takeover_m, start.planner_start_m):
        agl = point[2] - ground(point[0], point[1])
        assert BAND[0] - 1e-9 <= agl <= BAND[1] + 1e-9


def test_a_stopped_vehicle_starts_where_it_is_without_a_lead_in() -> None:
    here = np.array([10.0, 20.0, 560.0])
    start = project_start(here, (0.1, 0.0), 5.0, ground, BAND, heading_deg=45.0)
    assert start.lead_in_m == 0.0
    assert np.array_equal(start.takeover_m[:2], here[:2])
    assert np.array_equal(start.planner_start_m, start.takeover_m)


def test_the_altitude_is_clamped_into_the_band() -> None:
    low = project_start(np.array([0.0, 0.0, 505.0]), (0.0, 10.0), 1.0, ground, BAND)
    assert low.takeover_m[2] == pytest.approx(ground(0.0, 10.0) + BAND[0])
    high = project_start(np.array([0.0, 0.0, 900.0]), (0.0, 10.0), 1.0, ground, BAND)
    assert high.takeover_m[2] == pytest.approx(ground(0.0, 10.0) + BAND[1])


def test_turn_angles() -> None:
    origin = np.zeros(2)
    assert turn_angle_deg(90.0, origin, np.array([1.0, 0.0])) == pytest.approx(0.0)
    assert turn_angle_deg(90.0, origin, np.array([-1.0, 0.0])) == pytest.approx(180.0)
    assert turn_angle_deg(0.0, origin, np.array([1.0, 1.0])) == pytest.approx(45.0)
    assert turn_angle_deg(None, origin, np.array([1.0, 1.0])) == 0.0


def test_a_negative_lead_time_is_refused() -> None:
    with pytest.raises(ValueError, match="lead_time_s"):
        project_start(np.zeros(3), (1.0, 0.0), -1.0, ground, BAND)
