"""The swarm engine: convergence, determinism, seeds, progress and cancellation."""

from __future__ import annotations

import numpy as np
import pytest

from gcs_planner.planning.swarm import ALGORITHMS, SwarmResult, SwarmSettings, run_swarm

LOWER = np.full(6, -10.0)
UPPER = np.full(6, 10.0)
TARGET = np.array([3.0, -2.0, 1.0, 4.0, 0.5, -7.0])


def sphere(positions: np.ndarray) -> np.ndarray:
    result: np.ndarray = ((positions - TARGET) ** 2).sum(axis=1)
    return result


def _run(name: str, seed: int = 0, **settings: object) -> SwarmResult:
    options = SwarmSettings(particles=40, iterations=60, **settings)  # type: ignore[arg-type]
    strategy = ALGORITHMS[name](options)
    return run_swarm(sphere, LOWER, UPPER, strategy, options, np.random.default_rng(seed))


def test_registry_names() -> None:
    assert set(ALGORITHMS) == {"pso", "ldwpso", "cpso", "ipso"}


@pytest.mark.parametrize("name", ["ldwpso", "cpso", "ipso"])
def test_converging_variants_find_the_minimum(name: str) -> None:
    result = _run(name)
    assert result.best_cost < 0.05
    np.testing.assert_allclose(result.best_position, TARGET, atol=0.3)


@pytest.mark.parametrize(
    ("name", "settings"),
    [
        ("pso", {}),
        ("ldwpso", {}),
        ("cpso", {}),
        ("ipso", {}),
        ("ipso", {"cauchy_target": "personal"}),
        ("ipso", {"mutation_form": "literal"}),
    ],
)
def test_history_is_the_best_so_far(name: str, settings: dict[str, object]) -> None:
    """After every iteration the history holds the lowest cost evaluated so far (swarm and
    mutants alike), and the result is the position that scored it."""
    calls: list[np.ndarray] = []

    def recording(positions: np.ndarray) -> np.ndarray:
        values = sphere(positions)
        calls.append(values.min())
        return values

    options = SwarmSettings(particles=40, iterations=60, **settings)  # type: ignore[arg-type]
    result = run_swarm(
        recording, LOWER, UPPER, ALGORITHMS[name](options), options, np.random.default_rng(0)
    )
    assert len(result.history) == 60 and len(calls) == 61  # the initial swarm, then each step
    np.testing.assert_array_equal(result.history, np.minimum.accumulate(calls)[1:])
    assert result.best_cost == min(calls)
    assert result.best_cost == pytest.approx(float(sphere(result.best_position[None])[0]), rel=1e-5)
    assert (result.best_position >= LOWER).all() and (result.best_position <= UPPER).all()


@pytest.mark.parametrize("name", ["pso", "ipso"])
def test_same_seed_same_run_bit_for_bit(name: str) -> None:
    first, second = _run(name, seed=7), _run(name, seed=7)
    assert first.history == second.history
    assert np.array_equal(first.best_position, second.best_position)
    other = _run(name, seed=8)
    assert other.history != first.history


def test_float64_precision_is_deterministic_too() -> None:
    assert (
        _run("ipso", seed=3, precision="float64").history
        == _run("ipso", seed=3, precision="float64").history
    )


def test_mutation_counts_its_evaluations() -> None:
    with_mutation = _run("ipso", cauchy_mutants=5)
    without = _run("ipso", mutation=False)
    assert with_mutation.evaluations == 40 + 60 * (40 + 5)
    assert without.evaluations == 40 + 60 * 40


def test_literal_mutation_runs_inside_the_bounds() -> None:
    result = _run("ipso", mutation_form="literal", learning_form="literal")
    assert np.isfinite(result.best_cost)
    assert (result.best_position >= LOWER).all() and (result.best_position <= UPPER).all()


def test_seed_positions_enter_the_initial_swarm() -> None:
    options = SwarmSettings(particles=20, iterations=1)
    strategy = ALGORITHMS["pso"](options)
    result = run_swarm(
        sphere,
        LOWER,
        UPPER,
        strategy,
        options,
        np.random.default_rng(0),
        seed_positions=TARGET[None, :],
    )
    assert result.best_cost == pytest.approx(0.0, abs=1e-9)


def test_progress_reports_every_iteration_and_can_cancel() -> None:
    calls: list[tuple[int, int, float]] = []
    options = SwarmSettings(particles=10, iterations=5)
    strategy = ALGORITHMS["ipso"](options)
    run_swarm(
        sphere,
        LOWER,
        UPPER,
        strategy,
        options,
        np.random.default_rng(0),
        progress=lambda k, of, best: calls.append((k, of, best)),
    )
    assert [c[:2] for c in calls] == [(k, 5) for k in range(1, 6)]

    class CancelledError(Exception):
        pass

    def cancel(k: int, of: int, best: float) -> None:
        if k == 2:
            raise CancelledError

    with pytest.raises(CancelledError):
        run_swarm(
            sphere, LOWER, UPPER, strategy, options, np.random.default_rng(0), progress=cancel
        )


def test_empty_budget_is_refused() -> None:
    options = SwarmSettings(particles=0, iterations=5)
    with pytest.raises(ValueError, match="particles"):
        run_swarm(
            sphere, LOWER, UPPER, ALGORITHMS["pso"](options), options, np.random.default_rng(0)
        )


def test_the_cost_sees_the_swarm_and_its_mutants_in_one_float32_batch() -> None:
    shapes: list[tuple[tuple[int, ...], np.dtype[np.generic]]] = []

    def recording(positions: np.ndarray) -> np.ndarray:
        shapes.append((positions.shape, positions.dtype))
        return sphere(positions)

    options = SwarmSettings(particles=12, iterations=3, cauchy_mutants=4)
    run_swarm(
        recording, LOWER, UPPER, ALGORITHMS["ipso"](options), options, np.random.default_rng(0)
    )
    assert shapes == [((12, 6), np.dtype(np.float32))] + [((16, 6), np.dtype(np.float32))] * 3


def test_zero_mutants_is_plain_ipso_without_mutant_evaluations() -> None:
    result = _run("ipso", cauchy_mutants=0)
    assert result.evaluations == 40 + 60 * 40
    assert np.isfinite(result.best_cost)
