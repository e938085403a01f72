"""The cost terms against hand-computed cases (flat terrain at 100 m, AGL band [30, 120] m)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from gcs_planner.planning.cost import PathCost, nodes_amsl, search_bounds
from gcs_planner.planning.problem import PlanningProblem

from .scenarios import blocked_problem, problem_from, scenario_data


def _cost(problem: PlanningProblem, nodes: int = 1, **options: Any) -> PathCost:
    options.setdefault("precision", "float64")
    options.setdefault("samples_per_segment", 4)
    return PathCost(problem, nodes, **options)


def _threat_problem(**threat: Any) -> PlanningProblem:
    spec = {"x_m": 1000.0, "y_m": 1110.0, "radius_m": 100.0, **threat}
    return problem_from(scenario_data(threats=[spec]))


def test_straight_path_costs_its_length() -> None:
    cost = _cost(problem_from(scenario_data()))
    terms = cost.breakdown(np.array([[1000.0, 1000.0, 50.0]]))
    assert terms.length[0] == pytest.approx(1800.0)
    assert terms.smoothness[0] == pytest.approx(0.0)
    assert terms.altitude[0] == 0.0 and terms.threat[0] == 0.0 and terms.violation[0] == 0.0
    assert terms.total[0] == pytest.approx(1800.0)


def test_detour_length_and_turn_angle() -> None:
    cost = _cost(problem_from(scenario_data()))
    terms = cost.breakdown(np.array([[1000.0, 1400.0, 50.0]]))
    assert terms.length[0] == pytest.approx(2 * math.hypot(900.0, 400.0))
    turn = math.atan2(2 * 900.0 * 400.0, 900.0**2 - 400.0**2)
    assert terms.smoothness[0] == pytest.approx(turn)


def test_turn_over_90_degrees_uses_atan2() -> None:
    cost = _cost(problem_from(scenario_data()))
    path = np.array([[[0.0, 0.0, 150.0], [10.0, 0.0, 150.0], [0.0, 1.0, 150.0]]])
    terms = cost.path_breakdown(path)
    expected = math.pi - math.atan(0.1)  # eq. 4's arctan of the ratio would give -0.0997
    assert terms.smoothness[0] == pytest.approx(expected)
    assert expected > math.pi / 2


def test_zero_length_projection_has_no_turn_but_a_climb_change() -> None:
    cost = _cost(problem_from(scenario_data()))
    path = np.array([[[0.0, 0.0, 150.0], [0.0, 0.0, 160.0], [10.0, 0.0, 160.0]]])
    terms = cost.path_breakdown(path)
    assert np.isfinite(terms.total[0])
    assert terms.smoothness[0] == pytest.approx(math.pi / 2)  # climb pi/2 then 0
    assert terms.length[0] == pytest.approx(20.0)


def test_climb_coefficient_weights_the_climb_changes() -> None:
    problem = problem_from(scenario_data())
    path = np.array([[[0.0, 0.0, 150.0], [10.0, 0.0, 160.0], [20.0, 0.0, 160.0]]])
    base = _cost(problem).path_breakdown(path).smoothness[0]
    doubled = _cost(problem, climb_coefficient=2.0).path_breakdown(path).smoothness[0]
    assert base == pytest.approx(math.atan2(10.0, 10.0))
    assert doubled == pytest.approx(2 * base)


def test_altitude_term_is_the_standard_deviation_of_the_nodes() -> None:
    cost = _cost(problem_from(scenario_data()), nodes=3)
    particle = np.array([[500.0, 1000.0, 40.0, 1000.0, 1000.0, 50.0, 1500.0, 1000.0, 60.0]])
    terms = cost.breakdown(particle)
    assert terms.altitude[0] == pytest.approx(math.sqrt(200.0 / 3.0))


def test_danger_zone_cost() -> None:
    # Collision radius R + D = 102 m, danger radius R + D + S = 122 m; the path passes 110 m off.
    cost = _cost(_threat_problem())
    path = np.array([[[0.0, 1000.0, 150.0], [2000.0, 1000.0, 150.0]]])
    terms = cost.path_breakdown(path)
    assert terms.threat[0] == pytest.approx(12.0)
    assert terms.violation[0] == 0.0


def test_beyond_the_danger_zone_costs_nothing() -> None:
    cost = _cost(_threat_problem(y_m=1200.0))
    path = np.array([[[0.0, 1000.0, 150.0], [2000.0, 1000.0, 150.0]]])
    assert cost.path_breakdown(path).threat[0] == 0.0


def test_grazing_the_collision_zone() -> None:
    touching = _cost(_threat_problem(y_m=1102.0))
    path = np.array([[[0.0, 1000.0, 150.0], [2000.0, 1000.0, 150.0]]])
    terms = touching.path_breakdown(path)
    assert terms.violation[0] == pytest.approx(0.0, abs=1e-9)
    assert terms.threat[0] == pytest.approx(20.0)
    inside = _cost(_threat_problem(y_m=1101.0)).path_breakdown(path)
    assert inside.violation[0] == pytest.approx(1.0)
    assert inside.threat[0] == pytest.approx(20.0)  # the danger cost saturates at S


def test_segment_end_counts_when_the_threat_is_beyond_it() -> None:
    # The closest point of the segment is its end (1000, 1000); the threat sits 110 m east.
    cost = _cost(
        problem_from(scenario_data(threats=[{"x_m": 1110.0, "y_m": 1000.0, "radius_m": 100.0}]))
    )
    path = np.array([[[0.0, 1000.0, 150.0], [1000.0, 1000.0, 150.0]]])
    assert cost.path_breakdown(path).threat[0] == pytest.approx(12.0)


def test_threat_with_a_finite_top() -> None:
    cost = _cost(_threat_problem(y_m=1050.0, top_m=200.0))  # clear above 202 m AMSL
    above = np.array([[[0.0, 1000.0, 203.0], [2000.0, 1000.0, 203.0]]])
    terms = cost.path_breakdown(above)
    assert terms.threat[0] == 0.0
    low = np.array([[[0.0, 1000.0, 203.0], [2000.0, 1000.0, 201.0]]])
    terms = cost.path_breakdown(low)
    assert terms.violation[0] == pytest.approx(52.0)
    assert terms.threat[0] == pytest.approx(20.0)


@pytest.mark.parametrize("clearance", ["exact", "envelope"])
def test_clearance_below_the_band_is_a_violation(clearance: str) -> None:
    cost = _cost(problem_from(scenario_data()), clearance=clearance, samples_per_segment=4)
    path = np.array([[[0.0, 1000.0, 120.0], [2000.0, 1000.0, 120.0]]])  # 20 m AGL, band from 30
    terms = cost.path_breakdown(path)
    assert terms.violation[0] == pytest.approx(4 * 10.0)
    high = np.array([[[0.0, 1000.0, 250.0], [2000.0, 1000.0, 250.0]]])  # 150 m AGL, band to 120
    assert cost.path_breakdown(high).violation[0] == pytest.approx(4 * 30.0)


def test_penalty_is_large_finite_and_grows_with_depth() -> None:
    cost = _cost(problem_from(scenario_data()))
    paths = np.array(
        [
            [[0.0, 1000.0, 150.0], [2000.0, 1000.0, 150.0]],
            [[0.0, 1000.0, 125.0], [2000.0, 1000.0, 125.0]],
            [[0.0, 1000.0, 110.0], [2000.0, 1000.0, 110.0]],
        ]
    )
    totals = cost.path_breakdown(paths).total
    assert np.isfinite(totals).all()
    assert totals[0] + cost.penalty_offset < totals[1] < totals[2]


def test_swarm_evaluation_matches_row_by_row() -> None:
    problem = blocked_problem()
    cost = PathCost(problem, 5, precision="float64")
    lower, upper = search_bounds(problem, 5)
    positions = lower + np.random.default_rng(4).random((16, 15)) * (upper - lower)
    together = cost(positions)
    assert together.shape == (16,)
    single = np.array([cost(positions[i : i + 1])[0] for i in range(16)])
    np.testing.assert_allclose(together, single, rtol=1e-12)
    fast = PathCost(problem, 5)(positions.astype(np.float32))
    np.testing.assert_allclose(fast, together, rtol=1e-3)


def test_nodes_amsl_adds_the_ground() -> None:
    problem = problem_from(scenario_data())
    nodes = nodes_amsl(problem, np.array([[500.0, 600.0, 40.0, 700.0, 800.0, 90.0]]))
    np.testing.assert_allclose(nodes[0], [[500.0, 600.0, 140.0], [700.0, 800.0, 190.0]])


def test_search_bounds_layout() -> None:
    problem = problem_from(scenario_data())
    lower, upper = search_bounds(problem, 2)
    np.testing.assert_array_equal(lower, [0, 0, 30, 0, 0, 30])
    np.testing.assert_array_equal(upper, [2000, 2000, 120, 2000, 2000, 120])


def test_nodes_are_flown_along_the_track_whatever_their_order() -> None:
    problem = blocked_problem()
    cost = PathCost(problem, 4, precision="float64")
    lower, upper = search_bounds(problem, 4)
    particle = lower + np.random.default_rng(8).random((1, 12)) * (upper - lower)
    shuffled = particle.reshape(4, 3)[[2, 0, 3, 1]].reshape(1, 12)
    assert cost(shuffled)[0] == pytest.approx(cost(particle)[0], rel=1e-12)
    nodes = cost.decode(shuffled)[0]
    direction = problem.goal_m[:2] - problem.start_m[:2]
    along = nodes[:, :2] @ direction
    assert (np.diff(along) >= 0).all()
    as_given = PathCost(problem, 4, precision="float64", node_order="as_given")
    np.testing.assert_allclose(as_given.decode(shuffled)[0], nodes_amsl(problem, shuffled)[0])
