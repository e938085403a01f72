"""The swarm's exchangeable parts: initialisation, inertia schedule, learning-factor schedule and
mutation (Table 1 and eq. 12-19, read with the notes). Schedules take k in [0, T]."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

# Points the logistic map (mu = 4) sends to a fixed point or that are fixed points themselves.
LOGISTIC_BAD_POINTS = (0.0, 0.25, 0.5, 0.75, 1.0)


class Initializer(Protocol):
    def __call__(
        self, rng: np.random.Generator, lower: FloatArray, upper: FloatArray, count: int
    ) -> FloatArray: ...


class InertiaSchedule(Protocol):
    def __call__(self, k: float, total: float) -> float: ...


class LearningSchedule(Protocol):
    def __call__(self, k: float, total: float) -> tuple[float, float]: ...


@dataclass(frozen=True)
class UniformInit:
    """Positions uniform in the bounds."""

    def __call__(
        self, rng: np.random.Generator, lower: FloatArray, upper: FloatArray, count: int
    ) -> FloatArray:
        result: FloatArray = lower + rng.random((count, lower.size)) * (upper - lower)
        return result


def near_bad_points(values: FloatArray, margin: float) -> NDArray[np.bool_]:
    """Which values lie within `margin` of 0, 0.25, 0.5, 0.75 or 1."""
    offset = np.abs(values - 0.5)  # 0.5 -> 0; 0.25, 0.75 -> 0.25; 0, 1 -> 0.5
    result: NDArray[np.bool_] = (offset < margin) | (np.abs(offset - 0.25) < margin)
    result |= offset > 0.5 - margin
    return result


def _avoid_bad(values: FloatArray, rng: np.random.Generator, margin: float) -> None:
    """Redraw, in place, values within `margin` of the logistic map's (eventually) fixed points."""
    for _ in range(100):
        bad = near_bad_points(values, margin)
        if not bad.any():
            return
        values[bad] = rng.uniform(margin, 1.0 - margin, int(bad.sum()))


@dataclass(frozen=True)
class ChaosInit:
    """Logistic-map initialisation (eq. 12): z_{i+1} = mu z_i (1 - z_i), mapped onto the bounds.

    Every coordinate follows its own chaotic sequence across the particles (particle i + 1's
    coordinate d is the map applied to particle i's), as in CPSO. The particles are split into
    `chains` consecutive runs with independent seeds, so that the Python-level recursion takes
    about count / chains steps. Seeds are uniform in (0, 1) away from 0, 0.25, 0.5, 0.75 and 1
    (fixed points of the map, or points mapped onto one); `burn_in` iterations are discarded
    first, and any value that lands near one of those points is redrawn, so no sequence
    collapses. (The map's values follow its invariant arcsine density, denser near the bounds.)"""

    mu: float = 4.0
    burn_in: int = 20
    margin: float = 1e-6
    chains: int = 10

    def sequence(self, rng: np.random.Generator, count: int, dims: int) -> FloatArray:
        """(count, dims) chaotic values in (0, 1)."""
        chains = max(1, min(self.chains, count))
        steps = -(-count // chains)  # ceil
        z = rng.uniform(self.margin, 1.0 - self.margin, (chains, dims))
        _avoid_bad(z, rng, self.margin)
        for _ in range(self.burn_in):
            z = self.mu * z * (1.0 - z)
            _avoid_bad(z, rng, self.margin)
        out = np.empty((chains, steps, dims))
        for i in range(steps):
            z = self.mu * z * (1.0 - z)
            _avoid_bad(z, rng, self.margin)
            out[:, i] = z
        result: FloatArray = out.reshape(chains * steps, dims)[:count]
        return result

    def __call__(
        self, rng: np.random.Generator, lower: FloatArray, upper: FloatArray, count: int
    ) -> FloatArray:
        result: FloatArray = lower + self.sequence(rng, count, lower.size) * (upper - lower)
        return result


@dataclass(frozen=True)
class ConstantInertia:
    w: float = 1.0

    def __call__(self, k: float, total: float) -> float:
        return self.w


@dataclass(frozen=True)
class LinearInertia:
    """LDWPSO: w falls linearly from w_max to w_min."""

    w_max: float = 0.9
    w_min: float = 0.4

    def __call__(self, k: float, total: float) -> float:
        return self.w_max - (self.w_max - self.w_min) * (k / total)


@dataclass(frozen=True)
class NonlinearInertia:
    """Eq. 13: w = w_max - (w_max - w_min) (2k/T - (k/T)^2)."""

    w_max: float = 0.9
    w_min: float = 0.4

    def __call__(self, k: float, total: float) -> float:
        r = k / total
        return self.w_max - (self.w_max - self.w_min) * (2.0 * r - r * r)


@dataclass(frozen=True)
class ConstantLearning:
    c1: float = 1.5
    c2: float = 1.2

    def __call__(self, k: float, total: float) -> tuple[float, float]:
        return self.c1, self.c2


@dataclass(frozen=True)
class ExponentialLearning:
    """The notes' reading of eq. 14-15: c1 rises c1_min -> c1_max and c2 falls c2_max -> c2_min,
    both exponentially: c1 = c1_min (c1_max/c1_min)^(k/T), c2 = c2_max (c2_min/c2_max)^(k/T)."""

    c1_min: float = 1.2
    c1_max: float = 1.5
    c2_min: float = 1.2
    c2_max: float = 1.5

    def __call__(self, k: float, total: float) -> tuple[float, float]:
        r = k / total
        c1 = self.c1_min * (self.c1_max / self.c1_min) ** r
        c2 = self.c2_max * (self.c2_min / self.c2_max) ** r
        return c1, c2


@dataclass(frozen=True)
class LiteralExponentialLearning:
    """Eq. 14-15 as printed: c = exp(c_min + k (c_max - c_min) / T) (3.3 -> 4.5 for both)."""

    c1_min: float = 1.2
    c1_max: float = 1.5
    c2_min: float = 1.2
    c2_max: float = 1.5

    def __call__(self, k: float, total: float) -> tuple[float, float]:
        r = k / total
        c1 = math.exp(self.c1_min + r * (self.c1_max - self.c1_min))
        c2 = math.exp(self.c2_min + r * (self.c2_max - self.c2_min))
        return c1, c2


def cauchy(rng: np.random.Generator, shape: tuple[int, ...]) -> FloatArray:
    """Eq. 18: CM = tan(pi (rand - 1/2)), rand uniform in (0, 1)."""
    u = rng.random(shape)
    result: FloatArray = np.tan(np.pi * (u - 0.5))
    return result


@dataclass(frozen=True, eq=False)  # holds arrays
class MutationDraws:
    """The random part of one iteration's Cauchy mutation, which never depends on the swarm.

    notes form: `steps` (m, D) float64, the Cauchy steps already masked (0 where a coordinate
    is kept) and scaled; `parents` (m,) the personal bests they mutate (target="personal"),
    None for copies of the global best. literal form: `steps` (N, D) float64 Cauchy numbers CM."""

    steps: FloatArray
    parents: NDArray[np.intp] | None = None


@dataclass(frozen=True)
class CauchyMutation:
    """Cauchy mutation (eq. 19).

    form="notes" (default): each iteration, `mutants` copies of the global best
    (target="best") or of as many randomly chosen personal bests (target="personal") get a
    Cauchy step on a random `rate` share of their coordinates (at least one), scaled by
    `scale * (upper - lower) * exp(-beta k / T)`; a mutant replaces what it came from only
    when it is better (greedy). form="literal": every particle's new position becomes
    X + X * CM * exp((1 - k) beta) (k counted from 1) before it is evaluated.

    `draw` makes all of an iteration's random draws up front (the engine draws them one
    iteration ahead); `apply_notes` / `apply_literal` then use them."""

    form: Literal["notes", "literal"] = "notes"
    scale: float = 0.05
    beta: float = 3.0
    mutants: int = 20
    rate: float = 0.1
    target: Literal["best", "personal"] = "best"

    def step_scale(self, k: float, total: float) -> float:
        """Multiplier of the step at iteration k of T (notes: exp(-beta k/T); literal:
        exp((1-k) beta) with k >= 1)."""
        if self.form == "literal":
            return math.exp((1.0 - max(k, 1.0)) * self.beta)
        return self.scale * math.exp(-self.beta * k / total)

    def mutant_count(self, particles: int) -> int:
        """Mutants evaluated per iteration (notes form; 0 for the literal form)."""
        if self.form == "literal":
            return 0
        return min(self.mutants, particles) if self.target == "personal" else self.mutants

    def draw(
        self,
        rng: np.random.Generator,
        k: float,
        total: float,
        lower: FloatArray,
        upper: FloatArray,
        particles: int,
    ) -> MutationDraws:
        """Iteration k's draws for a swarm of `particles` in the (D,) box [lower, upper]."""
        dims = lower.size
        if self.form == "literal":
            return MutationDraws(cauchy(rng, (particles, dims)))
        parents = None
        if self.target == "personal":
            parents = rng.choice(particles, self.mutant_count(particles), replace=False)
        steps = self.masked_steps(rng, self.mutant_count(particles), k, total, lower, upper)
        return MutationDraws(steps, parents)

    def masked_steps(
        self,
        rng: np.random.Generator,
        count: int,
        k: float,
        total: float,
        lower: FloatArray,
        upper: FloatArray,
    ) -> FloatArray:
        """(count, D) scaled Cauchy steps, 0 outside a random `rate` share of each row's
        coordinates (at least one per row)."""
        dims = lower.size
        mask = rng.random((count, dims)) < self.rate
        mask[np.arange(count), rng.integers(0, dims, count)] = True
        step = cauchy(rng, (count, dims)) * (upper - lower) * self.step_scale(k, total)
        result: FloatArray = np.where(mask, step, 0.0)
        return result

    def apply_notes(
        self,
        parents: NDArray[np.floating],
        steps: FloatArray,
        lower: FloatArray,
        upper: FloatArray,
        out: NDArray[np.floating] | None = None,
    ) -> NDArray[np.floating]:
        """Mutants: `parents` ((m, D), or (D,) for copies of one parent) plus the (m, D) steps
        in float64, clipped to the bounds; written into `out` ((m, D), any float dtype) if
        given."""
        mutants: FloatArray = np.add(parents, steps, dtype=np.float64)
        np.maximum(mutants, lower, out=mutants)
        np.minimum(mutants, upper, out=mutants)
        if out is None:
            return mutants
        out[...] = mutants
        return out

    def apply_literal(
        self, positions: NDArray[np.floating], numbers: FloatArray, k: float, total: float
    ) -> None:
        """The literal eq. 19 on every particle, in place, with the (N, D) Cauchy `numbers`."""
        positions += positions * numbers * self.step_scale(k, total)
