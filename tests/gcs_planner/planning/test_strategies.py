"""Schedules (Table 1, eq. 13-15), chaos initialisation (eq. 12) and Cauchy mutation (eq. 18-19)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from gcs_planner.planning.strategies import (
    CauchyMutation,
    ChaosInit,
    ConstantInertia,
    ConstantLearning,
    ExponentialLearning,
    LinearInertia,
    LiteralExponentialLearning,
    NonlinearInertia,
    UniformInit,
    cauchy,
    near_bad_points,
)
from gcs_planner.planning.swarm import ALGORITHMS, SwarmSettings

T = 200


def _schedule(name: str, k: float) -> tuple[float, float, float]:
    strategy = ALGORITHMS[name](SwarmSettings())
    c1, c2 = strategy.learning(k, T)
    return strategy.inertia(k, T), c1, c2


@pytest.mark.parametrize(
    ("name", "k", "expected"),
    [
        ("pso", 0, (1.0, 1.5, 1.2)),
        ("pso", T / 2, (1.0, 1.5, 1.2)),
        ("pso", T, (1.0, 1.5, 1.2)),
        ("ldwpso", 0, (0.9, 1.5, 1.2)),
        ("ldwpso", T / 2, (0.65, 1.5, 1.2)),
        ("ldwpso", T, (0.4, 1.5, 1.2)),
        ("cpso", 0, (0.9, 1.5, 1.2)),
        ("cpso", T / 2, (0.65, 1.5, 1.2)),
        ("cpso", T, (0.4, 1.5, 1.2)),
        # eq. 13: w = 0.9 - 0.5 (2r - r^2): r = 0.5 -> 0.9 - 0.5 * 0.75 = 0.525
        # notes' eq. 14-15: c1 = 1.2 (1.5/1.2)^r, c2 = 1.5 (1.2/1.5)^r; at r = 0.5 both sqrt(1.8)
        ("ipso", 0, (0.9, 1.2, 1.5)),
        ("ipso", T / 2, (0.525, math.sqrt(1.8), math.sqrt(1.8))),
        ("ipso", T, (0.4, 1.5, 1.2)),
    ],
)
def test_schedules(name: str, k: float, expected: tuple[float, float, float]) -> None:
    assert _schedule(name, k) == pytest.approx(expected)


def test_literal_learning_factors_as_printed() -> None:
    learning = LiteralExponentialLearning()
    assert learning(0, T) == pytest.approx((math.exp(1.2), math.exp(1.2)))
    assert learning(T / 2, T) == pytest.approx((math.exp(1.35), math.exp(1.35)))
    assert learning(T, T) == pytest.approx((math.exp(1.5), math.exp(1.5)))
    strategy = ALGORITHMS["ipso"](SwarmSettings(learning_form="literal"))
    assert strategy.learning(0, T) == pytest.approx((math.exp(1.2), math.exp(1.2)))


def test_overrides_reach_the_schedules() -> None:
    strategy = ALGORITHMS["ldwpso"](SwarmSettings(w_max=1.2, w_min=0.2, c1=2.0, c2=0.5))
    assert strategy.inertia(0, 10) == pytest.approx(1.2)
    assert strategy.inertia(10, 10) == pytest.approx(0.2)
    assert strategy.learning(3, 10) == (2.0, 0.5)
    assert ConstantInertia(0.7)(5, 10) == 0.7
    assert ConstantLearning(1.0, 2.0)(5, 10) == (1.0, 2.0)


def test_inertia_schedules_are_monotone() -> None:
    ks = np.linspace(0, T, 41)
    for schedule in (LinearInertia(), NonlinearInertia()):
        values = [schedule(k, T) for k in ks]
        assert all(a >= b for a, b in itertools.pairwise(values))
    c1s, c2s = zip(*(ExponentialLearning()(k, T) for k in ks), strict=True)
    assert list(c1s) == sorted(c1s) and list(c2s) == sorted(c2s, reverse=True)


def test_ablation_switches() -> None:
    plain = ALGORITHMS["ipso"](SwarmSettings(chaos_init=False, adaptive=False, mutation=False))
    assert isinstance(plain.initializer, UniformInit)
    assert isinstance(plain.inertia, LinearInertia)
    assert plain.mutation is None
    full = ALGORITHMS["ipso"](SwarmSettings())
    assert isinstance(full.initializer, ChaosInit)
    assert isinstance(full.mutation, CauchyMutation)


@pytest.mark.parametrize(("count", "dims"), [(500, 60), (7, 30), (3, 3)])
def test_chaos_init_stays_in_bounds_and_avoids_fixed_points(count: int, dims: int) -> None:
    rng = np.random.default_rng(5)
    lower = np.linspace(-50.0, 0.0, dims)
    upper = lower + np.linspace(1.0, 300.0, dims)
    positions = ChaosInit()(rng, lower, upper, count)
    assert positions.shape == (count, dims)
    assert (positions > lower).all() and (positions < upper).all()
    z = ChaosInit().sequence(np.random.default_rng(5), count, dims)
    assert not near_bad_points(z, 1e-6).any()
    assert len(np.unique(np.round(z, 12))) == z.size  # no sequence got stuck


def test_chaos_sequence_follows_the_logistic_map() -> None:
    # Each coordinate runs its own sequence across the particles of a chain.
    z = ChaosInit(burn_in=0, chains=1).sequence(np.random.default_rng(1), 50, 10)
    np.testing.assert_allclose(z[1:], 4.0 * z[:-1] * (1.0 - z[:-1]), rtol=1e-12)
    chained = ChaosInit(burn_in=0, chains=5).sequence(np.random.default_rng(1), 50, 10)
    runs = chained.reshape(5, 10, 10)  # 5 chains of 10 particles
    np.testing.assert_allclose(runs[:, 1:], 4.0 * runs[:, :-1] * (1.0 - runs[:, :-1]), rtol=1e-12)
    # Coordinates of one particle are not functions of each other.
    assert abs(np.corrcoef(chained[:, 0], chained[:, 1])[0, 1]) < 0.5


def test_chaos_init_recovers_from_a_fixed_point_seed() -> None:
    z = np.array([0.75, 0.0, 0.5, 0.25, 1.0, 0.3])
    assert near_bad_points(z, 1e-6)[:5].all() and not near_bad_points(z, 1e-6)[5]


def test_cauchy_operator_is_heavy_tailed_and_centred() -> None:
    samples = cauchy(np.random.default_rng(2), (200_000,))
    assert abs(np.median(samples)) < 0.02
    quartiles = np.quantile(samples, [0.25, 0.75])
    np.testing.assert_allclose(quartiles, [-1.0, 1.0], atol=0.03)  # standard Cauchy
    assert (np.abs(samples) > 100).mean() == pytest.approx(2 / (100 * math.pi), rel=0.2)


def test_notes_mutation_is_scaled_by_the_range_and_decays() -> None:
    mutation = CauchyMutation(scale=0.05, beta=3.0, mutants=400, rate=0.1)
    assert mutation.step_scale(0, T) == pytest.approx(0.05)
    assert mutation.step_scale(T, T) == pytest.approx(0.05 * math.exp(-3.0))
    lower, upper = np.zeros(30), np.full(30, 1000.0)
    best = np.full(30, 500.0)

    def mutants(k: float) -> np.ndarray:
        drawn = mutation.draw(np.random.default_rng(3), k, T, lower, upper, particles=500)
        return np.asarray(mutation.apply_notes(best, drawn.steps, lower, upper))

    early, late = mutants(0), mutants(T)
    assert (early >= lower).all() and (early <= upper).all()
    changed = early != best
    assert changed.any(axis=1).all()  # every mutant moves at least one coordinate
    assert 0.05 < changed.mean() < 0.2  # about `rate` of the coordinates
    assert np.median(np.abs(early - best)[changed]) > 5 * np.median(np.abs(late - best)[changed])


def test_literal_mutation_scales_by_the_coordinate() -> None:
    mutation = CauchyMutation(form="literal", beta=1.0)
    assert mutation.step_scale(1, T) == 1.0
    assert mutation.step_scale(3, T) == pytest.approx(math.exp(-2.0))
    numbers = cauchy(np.random.default_rng(0), (4, 5))
    positions = np.zeros((4, 5))
    mutation.apply_literal(positions, numbers, 1, T)
    assert (positions == 0).all()  # X + X * CM * ... leaves the origin where it is
    positions = np.full((4, 5), 2.0)
    mutation.apply_literal(positions, numbers, 3, T)
    np.testing.assert_allclose(positions, 2.0 + 2.0 * numbers * math.exp(-2.0))


def test_notes_mutants_are_the_best_plus_the_drawn_steps_clipped() -> None:
    """`draw` then `apply_notes` (how the engine mutates): parent + step, inside the box."""
    mutation = CauchyMutation(mutants=7, rate=0.2)
    lower, upper = np.zeros(9), np.full(9, 100.0)
    best = np.linspace(1.0, 99.0, 9)
    drawn = mutation.draw(np.random.default_rng(4), 10, T, lower, upper, particles=50)
    assert drawn.parents is None and drawn.steps.shape == (7, 9)
    direct = np.asarray(mutation.apply_notes(best, drawn.steps, lower, upper))
    np.testing.assert_array_equal(direct, np.clip(best + drawn.steps, lower, upper))
    into = np.empty((7, 9), np.float32)
    mutation.apply_notes(best, drawn.steps, lower, upper, out=into)
    np.testing.assert_array_equal(into, direct.astype(np.float32))


def test_personal_mutation_draws_distinct_parents() -> None:
    mutation = CauchyMutation(mutants=30, target="personal")
    lower, upper = np.zeros(4), np.ones(4)
    drawn = mutation.draw(np.random.default_rng(5), 0, T, lower, upper, particles=12)
    assert drawn.parents is not None
    assert sorted(drawn.parents.tolist()) == list(range(12))  # capped at the swarm's size
    assert mutation.mutant_count(12) == 12 and drawn.steps.shape == (12, 4)


def test_literal_mutation_draws_one_cauchy_number_per_coordinate() -> None:
    mutation = CauchyMutation(form="literal")
    lower, upper = np.zeros(3), np.ones(3)
    drawn = mutation.draw(np.random.default_rng(6), 1, T, lower, upper, particles=5)
    np.testing.assert_array_equal(drawn.steps, cauchy(np.random.default_rng(6), (5, 3)))
    assert mutation.mutant_count(5) == 0
