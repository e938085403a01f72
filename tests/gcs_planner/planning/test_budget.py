"""The memory estimate of a budget: above what plan() really allocates, and not far above it."""

from __future__ import annotations

import tracemalloc

import pytest

from gcs_planner.planning.budget import plan_memory, swarm_memory_bytes
from gcs_planner.planning.planner import PlanOptions, plan
from gcs_planner.planning.swarm import SwarmSettings

from .scenarios import problem_from, scenario_data


def _threats(count: int) -> list[dict[str, float]]:
    return [
        {"x_m": 300.0 + (i * 137.0) % 1400.0, "y_m": 300.0 + (i * 211.0) % 1400.0, "radius_m": 30.0}
        for i in range(count)
    ]


def _peak_bytes(options: PlanOptions, threats: int) -> int:
    problem = problem_from(scenario_data(threats=_threats(threats)))
    tracemalloc.start()
    try:
        plan(problem, options)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return peak


@pytest.mark.parametrize(
    ("algorithm", "particles", "nodes", "threats"),
    [("pso", 1500, 5, 0), ("ipso", 1500, 12, 8), ("ipso", 600, 20, 30)],
)
def test_the_estimate_bounds_the_measured_peak(
    algorithm: str, particles: int, nodes: int, threats: int
) -> None:
    options = PlanOptions(
        algorithm=algorithm, particles=particles, iterations=2, nodes=nodes, refine_nodes=False
    )
    mutants = SwarmSettings().cauchy_mutants if algorithm == "ipso" else 0
    estimate = plan_memory(particles, nodes, threats, 41 * 41, mutants=mutants)
    peak = _peak_bytes(options, threats)
    assert peak <= estimate.bytes <= 3 * peak, (peak, estimate.bytes)


def test_the_estimate_grows_with_the_swarm_not_less_than_linearly() -> None:
    small = swarm_memory_bytes(1000, 20, 6)
    assert swarm_memory_bytes(10_000_000, 20, 6) >= 10_000 * small * 0.99
    # the budget: 10 million particles is tens of GiB, far beyond any machine's RAM
    assert swarm_memory_bytes(10_000_000, 20, 6) > 100 * 2**30


def test_a_refined_retry_counts_its_larger_run() -> None:
    once = plan_memory(500, 20, 6, 0)
    refined = plan_memory(500, 20, 6, 0, refined_nodes=40)
    assert refined.nodes == 40 and refined.bytes > 1.5 * once.bytes


def test_impossible_budgets_are_refused() -> None:
    with pytest.raises(ValueError):
        swarm_memory_bytes(0, 20, 6)
