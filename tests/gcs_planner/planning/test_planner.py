"""plan(): statuses, determinism, seeding, progress; small budgets."""

from __future__ import annotations

import numpy as np
import pytest

from gcs_planner.planning.errors import ScenarioError
from gcs_planner.planning.feasibility import PathChecker
from gcs_planner.planning.planner import PlannerStatus, PlanOptions, PlanResult, plan
from gcs_planner.planning.problem import PlanningProblem
from gcs_planner.planning.seeds import straight_line_seeds

from .scenarios import blocked_problem, problem_from, scenario_data

SMALL = {"particles": 60, "iterations": 40, "nodes": 5}


@pytest.fixture(scope="module")
def problem() -> PlanningProblem:
    return blocked_problem()


@pytest.fixture(scope="module")
def result(problem: PlanningProblem) -> PlanResult:
    return plan(problem, PlanOptions(**SMALL))  # type: ignore[arg-type]


def test_feasible_plan_and_its_figures(problem: PlanningProblem, result: PlanResult) -> None:
    assert result.status is PlannerStatus.FEASIBLE and result.feasible
    assert result.algorithm == "ipso" and result.seed == 1
    assert result.nodes_local.shape == (5, 3)
    np.testing.assert_allclose(result.path_local[0], problem.start_m)
    np.testing.assert_allclose(result.path_local[-1], problem.goal_m)
    steps = np.linalg.norm(np.diff(result.path_local[:, :2], axis=0), axis=1)
    assert steps.max() <= 0.5 * problem.terrain.cell_x_m + 1e-6
    assert problem.min_agl_m <= result.min_agl_m <= result.max_agl_m <= problem.max_agl_m
    assert result.min_threat_clearance_m >= 0.0
    assert len(result.history) == 40
    assert all(b <= a for a, b in zip(result.history, result.history[1:], strict=False))
    assert result.cost is not None and result.cost.violation == 0.0
    assert result.cost.optimiser_violation == 0.0 and not result.retried
    assert result.history[-1] == pytest.approx(result.cost.total, rel=1e-6)
    straight_m = float(np.linalg.norm(problem.goal_m - problem.start_m))
    assert result.path_length_m > straight_m  # the threats force a detour
    assert result.particles == 60 and result.iterations == 40
    assert result.evaluations == 60 + 40 * (60 + 20)  # the initial swarm, then 20 mutants a step
    # The reported figures are the exact check's of the reported path.
    check = PathChecker(problem).check(result.path_local)
    assert check.feasible and result.min_agl_m == check.min_agl_m
    assert result.min_threat_clearance_m == check.min_threat_clearance_m


def test_same_seed_same_plan_bit_for_bit(problem: PlanningProblem, result: PlanResult) -> None:
    again = plan(problem, PlanOptions(**SMALL))  # type: ignore[arg-type]
    assert again.history == result.history
    assert np.array_equal(again.path_local, result.path_local)
    other = plan(problem, PlanOptions(seed=2, **SMALL))  # type: ignore[arg-type]
    assert not np.array_equal(other.nodes_local, result.nodes_local)


@pytest.mark.parametrize("algorithm", ["pso", "ldwpso", "cpso"])
def test_every_variant_runs(problem: PlanningProblem, algorithm: str) -> None:
    options = PlanOptions(algorithm=algorithm, particles=30, iterations=10, nodes=4)
    outcome = plan(problem, options)
    assert outcome.algorithm == algorithm and not outcome.seeded
    # Whatever the verdict, it is the exact check's verdict on the path reported, and the
    # reported violation is zero exactly when it is feasible.
    check = PathChecker(problem).check(outcome.path_local)
    assert outcome.feasible is check.feasible and outcome.reasons == check.reasons
    expected = PlannerStatus.FEASIBLE if check.feasible else PlannerStatus.INFEASIBLE
    assert outcome.status is expected
    assert outcome.cost is not None and (outcome.cost.violation == 0.0) is outcome.feasible
    assert outcome.attempts[-1].nodes in (4, 8) and outcome.nodes in (4, 8)


def test_a_wall_of_threats_is_infeasible() -> None:
    wall = [{"x_m": 1000.0, "y_m": float(y), "radius_m": 150.0} for y in range(0, 2001, 200)]
    problem = problem_from(
        scenario_data(
            threats=wall,
            start={"x_m": 100.0, "y_m": 1100.0, "agl_m": 50.0},
            goal={"x_m": 1900.0, "y_m": 1100.0, "agl_m": 50.0},
        )
    )
    outcome = plan(problem, PlanOptions(particles=30, iterations=15, nodes=4))
    assert outcome.status is PlannerStatus.INFEASIBLE and not outcome.feasible
    assert outcome.min_threat_clearance_m < 0
    assert any("collision zone" in reason for reason in outcome.reasons)
    assert outcome.cost is not None and np.isfinite(outcome.cost.total)


def test_seeding_option(problem: PlanningProblem) -> None:
    calls: list[tuple[int, int]] = []

    def source(
        p: PlanningProblem, n_nodes: int, n_paths: int, rng: np.random.Generator
    ) -> np.ndarray:
        calls.append((n_nodes, n_paths))
        return straight_line_seeds(p, n_nodes, n_paths, rng)

    seeded = plan(problem, PlanOptions(seed_source=source, seed_fraction=0.25, **SMALL))  # type: ignore[arg-type]
    assert seeded.seeded and calls == [(5, 15)]
    faithful = plan(problem, PlanOptions(seed_source=source, paper_faithful=True, **SMALL))  # type: ignore[arg-type]
    assert not faithful.seeded and len(calls) == 1
    off = plan(problem, PlanOptions(seed_source=source, seeding=False, **SMALL))  # type: ignore[arg-type]
    assert not off.seeded
    forced = plan(problem, PlanOptions(algorithm="pso", seed_source=source, seeding=True, **SMALL))  # type: ignore[arg-type]
    assert forced.seeded


def test_a_seed_source_of_the_wrong_shape_is_an_error(problem: PlanningProblem) -> None:
    def bad(p: PlanningProblem, n_nodes: int, n_paths: int, rng: np.random.Generator) -> np.ndarray:
        return np.zeros((n_paths, 2))

    with pytest.raises(ValueError, match="seed source"):
        plan(problem, PlanOptions(seed_source=bad, **SMALL))  # type: ignore[arg-type]


def test_straight_line_seeds_layout(problem: PlanningProblem) -> None:
    seeds = straight_line_seeds(problem, 4, 3, np.random.default_rng(0))
    assert seeds.shape == (3, 12)
    nodes = seeds.reshape(3, 4, 3)
    assert (nodes[..., 2] == 0.5 * (problem.min_agl_m + problem.max_agl_m)).all()


def test_bad_options_name_the_option(problem: PlanningProblem) -> None:
    for options, field in (
        (PlanOptions(algorithm="gwo"), "options.algorithm"),
        (PlanOptions(particles=0), "options.particles"),
        (PlanOptions(seed=-1), "options.seed"),
        (PlanOptions(swarm={"no_such_parameter": 1}), "options.swarm"),
    ):
        with pytest.raises(ScenarioError) as caught:
            plan(problem, options)
        assert caught.value.field == field


def test_swarm_overrides_reach_the_engine(problem: PlanningProblem) -> None:
    outcome = plan(problem, PlanOptions(swarm={"w_max": 0.8, "cauchy_mutants": 3}, **SMALL))  # type: ignore[arg-type]
    assert outcome.parameters["w_max"] == 0.8
    assert outcome.evaluations == 60 + 40 * (60 + 3)


def test_progress_and_cancellation(problem: PlanningProblem) -> None:
    seen: list[int] = []
    plan(
        problem,
        PlanOptions(particles=20, iterations=6, nodes=3),
        lambda k, of, best: seen.append(k),
    )
    assert seen == [1, 2, 3, 4, 5, 6]

    def cancel(k: int, of: int, best: float) -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        plan(problem, PlanOptions(particles=20, iterations=6, nodes=3), cancel)


def test_invalid_result_from_an_error() -> None:
    error = ScenarioError("start.agl_m", "outside the band", "invalid_start")
    outcome = PlanResult.invalid(error, "ipso", 3)
    assert outcome.status is PlannerStatus.INVALID_START and not outcome.feasible
    assert outcome.reasons == ["start.agl_m: outside the band"]
    assert outcome.path_local.shape == (0, 3) and outcome.path_length_m == 0.0


def test_the_demo_scenario_plans_feasibly_on_the_builtin_dem() -> None:
    from gcs_planner.planning.defaults import demo_scenario
    from gcs_planner.terrain_io import load_terrain

    scenario = demo_scenario()
    problem = PlanningProblem.from_scenario(scenario, load_terrain(scenario.terrain, None))
    outcome = plan(problem, PlanOptions(particles=100, iterations=40, nodes=10))
    assert outcome.feasible, outcome.reasons
    straight_m = float(np.linalg.norm(problem.goal_m[:2] - problem.start_m[:2]))
    assert outcome.path_length_m > straight_m  # the threats block the straight line
    assert outcome.min_threat_clearance_m >= 0.0


def test_a_spline_that_cuts_a_threat_falls_back(
    problem: PlanningProblem, monkeypatch: pytest.MonkeyPatch
) -> None:
    import gcs_planner.planning.planner as planner_module
    from gcs_planner.planning.smoothing import smooth_path

    kinds: list[str] = []

    def cutting(points: np.ndarray, step_m: float, kind: str = "cubic") -> np.ndarray:
        kinds.append(kind)
        if kind == "cubic":  # pretend the spline went straight through both threats
            return smooth_path(points[[0, -1]], step_m, "none")
        return smooth_path(points, step_m, kind)  # type: ignore[arg-type]

    monkeypatch.setattr(planner_module, "smooth_path", cutting)
    outcome = plan(problem, PlanOptions(**SMALL))  # type: ignore[arg-type]
    assert kinds[:2] == ["cubic", "pchip"]
    assert outcome.feasible and outcome.min_threat_clearance_m >= 0


def test_plan_or_invalid_turns_refusals_into_results() -> None:
    from gcs_planner.planning.planner import plan_or_invalid

    def refused() -> PlanningProblem:
        return problem_from(scenario_data(goal={"x_m": 5000.0, "y_m": 1000.0, "agl_m": 50.0}))

    outcome = plan_or_invalid(refused, PlanOptions(algorithm="cpso", seed=4))
    assert outcome.status is PlannerStatus.INVALID_GOAL and outcome.algorithm == "cpso"
    assert "goal.x_m" in outcome.reasons[0]
    fine = plan_or_invalid(
        lambda: problem_from(scenario_data()), PlanOptions(particles=10, iterations=3, nodes=2)
    )
    assert fine.status is PlannerStatus.FEASIBLE
    assert fine.parameters["node_order"] == "along_track" and fine.parameters["particles"] == 10


def test_auto_node_order_follows_a_route_that_doubles_back() -> None:
    problem = problem_from(scenario_data())  # start (100, 1000) -> goal (1900, 1000)

    def route(forward: bool) -> object:
        def source(p: PlanningProblem, n: int, m: int, rng: np.random.Generator) -> np.ndarray:
            xs = np.linspace(300.0, 1700.0, n) if forward else np.linspace(1700.0, 300.0, n)
            ys = np.full(n, 1600.0)
            nodes = np.stack([xs, ys, np.full(n, 60.0)], axis=1).reshape(1, 3 * n)
            return np.repeat(nodes, m, axis=0)

        return source

    options = {"particles": 20, "iterations": 3, "nodes": 4, "seed_fraction": 0.2}
    forward = plan(problem, PlanOptions(seed_source=route(True), **options))  # type: ignore[arg-type]
    assert forward.parameters["node_order"] == "along_track"
    backward = plan(problem, PlanOptions(seed_source=route(False), **options))  # type: ignore[arg-type]
    assert backward.parameters["node_order"] == "as_given"
    fixed_options = PlanOptions(seed_source=route(False), node_order="along_track", **options)  # type: ignore[arg-type]
    fixed = plan(problem, fixed_options)
    assert fixed.parameters["node_order"] == "along_track"


def test_a_retry_follows_a_best_particle_that_carries_a_violation() -> None:
    """The optimiser rates a segment clear of a threat with a top only when both ends are
    above it, so one node over the threat carries a violation although the flown path climbs
    above the top far from the zone and passes the exact check: the planner retries with
    twice the nodes and keeps the better run."""
    threat = {"x_m": 1000.0, "y_m": 1000.0, "radius_m": 100.0, "top_m": 150.0}
    problem = problem_from(scenario_data(threats=[threat]))  # ground 100 m, start/goal 150 m

    def over_the_threat(
        p: PlanningProblem, n_nodes: int, n_paths: int, rng: np.random.Generator
    ) -> np.ndarray:
        xs = np.array([1000.0]) if n_nodes == 1 else np.linspace(700.0, 1300.0, n_nodes)
        nodes = np.stack([xs, np.full(n_nodes, 1000.0), np.full(n_nodes, 110.0)], axis=1)
        return np.repeat(nodes.reshape(1, -1), n_paths, axis=0)

    options = PlanOptions(
        particles=1,
        iterations=1,
        nodes=1,
        seed_source=over_the_threat,
        seed_fraction=1.0,
        swarm={"velocity_fraction": 1e-9, "mutation": False},
    )
    outcome = plan(problem, options)
    first, second = outcome.attempts
    assert first.feasible and "still carries" in first.retry_reason
    assert second.nodes == 2 and second.retry_reason == ""
    assert outcome.feasible and outcome.nodes == 2 and second.cost < first.cost
    assert outcome.cost is not None and outcome.cost.optimiser_violation == 0.0


def test_a_goal_at_the_start_is_refused_unless_a_loiter_is_asked_for() -> None:
    same = {"x_m": 100.0, "y_m": 1000.0, "agl_m": 50.0}
    with pytest.raises(ScenarioError) as caught:
        problem_from(scenario_data(goal=dict(same)))
    assert caught.value.field == "goal" and caught.value.status == "invalid_goal"
    assert "loiter" in caught.value.reason
    loop = problem_from(scenario_data(goal=dict(same), loiter=True))
    outcome = plan(loop, PlanOptions(particles=20, iterations=5, nodes=3))
    np.testing.assert_allclose(outcome.path_local[0], outcome.path_local[-1])
    assert outcome.cost is not None and np.isfinite(outcome.cost.total)


def _cliff_problem(limit_deg: float | None) -> PlanningProblem:
    """A 50 m cell grid whose east half is a 1000 m plateau: the wall between needs about
    87 deg from a leg half a cell long."""
    grid = np.full((41, 41), 100.0)
    grid[:, 21:] = 1100.0
    uav = {"diameter_m": 2.0, "danger_margin_m": 20.0, "min_agl_m": 30.0, "max_agl_m": 120.0}
    if limit_deg is not None:
        uav["max_climb_deg"] = limit_deg
    return problem_from(
        scenario_data(terrain={"grid_m": grid.tolist(), "cell_size_m": 50.0}, uav=uav)
    )


def test_a_cliff_beyond_the_climb_limit_is_honestly_infeasible() -> None:
    options = PlanOptions(particles=40, iterations=20, nodes=4)
    free = plan(_cliff_problem(None), options)
    limited = plan(_cliff_problem(30.0), options)
    assert not limited.feasible
    assert any("steeper than max_climb_deg 30" in reason for reason in limited.reasons)
    assert limited.cost is not None and limited.cost.optimiser_violation > 0.0
    steepest = PathChecker(_cliff_problem(30.0)).check(free.path_local)
    assert not steepest.feasible  # the unlimited plan climbs the wall steeply
