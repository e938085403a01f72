"""One particle-swarm engine; PSO, LDWPSO, CPSO and IPSO are strategy combinations of it.

Variants (Table 1 defaults, every number overridable through `SwarmSettings`):
- `pso`: uniform init, constant w = 1, c1 = 1.5, c2 = 1.2.
- `ldwpso`: as pso with w falling linearly 0.9 -> 0.4.
- `cpso`: as ldwpso with logistic chaos initialisation (eq. 12, mu = 4).
- `ipso`: chaos init, eq. 13 inertia, exponential learning factors (c1 1.2 -> 1.5, c2
  1.5 -> 1.2; `learning_form="literal"` for eq. 14-15 as printed) and Cauchy mutation
  (`mutation_form="literal"` for eq. 19 as printed). `chaos_init`, `adaptive` and `mutation`
  switch each improvement off for the ablation.

The particle layout and search bounds are those of `gcs_planner.planning.cost` (3 numbers per
node: x_m, y_m, AGL height). Velocities are clamped to `velocity_fraction` of each coordinate's
range, positions to the bounds. Every random draw comes from the `np.random.Generator` passed in,
so a seed reproduces a run bit for bit.

Speed: the state lives in preallocated (N, D) arrays updated in place (bounds, velocity limits
and the global best held as full (N, D) arrays, so no operation broadcasts); the swarm and its
mutants share one (N + m, D) buffer that is the cost's input; r1 and r2 are drawn (float32)
into one reused (2, N, D) buffer; the schedules are computed once per run.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from gcs_planner.planning.strategies import (
    CauchyMutation,
    ChaosInit,
    ConstantInertia,
    ConstantLearning,
    ExponentialLearning,
    InertiaSchedule,
    Initializer,
    LearningSchedule,
    LinearInertia,
    LiteralExponentialLearning,
    NonlinearInertia,
    UniformInit,
)

FloatArray = NDArray[np.float64]
CostFunction = Callable[[FloatArray], FloatArray]
Progress = Callable[[int, int, float], None]
LeaderSink = Callable[[FloatArray], None]  # the leader's (D,) position after each iteration


@dataclass(frozen=True)
class SwarmSettings:
    """Budget and every parameter of the four variants (defaults: Table 1 and the notes)."""

    particles: int = 500
    iterations: int = 200
    w: float = 1.0  # PSO's constant inertia
    w_max: float = 0.9
    w_min: float = 0.4
    c1: float = 1.5  # PSO/LDWPSO/CPSO constant learning factors
    c2: float = 1.2
    c1_min: float = 1.2
    c1_max: float = 1.5
    c2_min: float = 1.2
    c2_max: float = 1.5
    chaos_mu: float = 4.0
    velocity_fraction: float = 0.2  # |v| <= velocity_fraction * range, per coordinate
    initial_velocity_fraction: float = 1.0  # initial v uniform in +-(this * v_max)
    learning_form: Literal["notes", "literal"] = "notes"
    mutation_form: Literal["notes", "literal"] = "notes"
    cauchy_scale: float = 0.05
    cauchy_beta: float = 3.0
    cauchy_mutants: int = 20
    cauchy_rate: float = 0.1
    cauchy_target: Literal["best", "personal"] = "best"
    chaos_init: bool = True  # IPSO ablation switches
    adaptive: bool = True
    mutation: bool = True
    precision: Literal["float32", "float64"] = "float32"


@dataclass(frozen=True)
class Strategy:
    initializer: Initializer
    inertia: InertiaSchedule
    learning: LearningSchedule
    mutation: CauchyMutation | None = None


def _pso(s: SwarmSettings) -> Strategy:
    return Strategy(UniformInit(), ConstantInertia(s.w), ConstantLearning(s.c1, s.c2))


def _ldwpso(s: SwarmSettings) -> Strategy:
    return Strategy(UniformInit(), LinearInertia(s.w_max, s.w_min), ConstantLearning(s.c1, s.c2))


def _cpso(s: SwarmSettings) -> Strategy:
    return Strategy(
        ChaosInit(s.chaos_mu), LinearInertia(s.w_max, s.w_min), ConstantLearning(s.c1, s.c2)
    )


def _ipso(s: SwarmSettings) -> Strategy:
    initializer: Initializer = ChaosInit(s.chaos_mu) if s.chaos_init else UniformInit()
    inertia: InertiaSchedule
    learning: LearningSchedule
    if not s.adaptive:
        inertia, learning = LinearInertia(s.w_max, s.w_min), ConstantLearning(s.c1, s.c2)
    elif s.learning_form == "literal":
        inertia = NonlinearInertia(s.w_max, s.w_min)
        learning = LiteralExponentialLearning(s.c1_min, s.c1_max, s.c2_min, s.c2_max)
    else:
        inertia = NonlinearInertia(s.w_max, s.w_min)
        learning = ExponentialLearning(s.c1_min, s.c1_max, s.c2_min, s.c2_max)
    mutation = (
        CauchyMutation(
            s.mutation_form,
            s.cauchy_scale,
            s.cauchy_beta,
            s.cauchy_mutants,
            s.cauchy_rate,
            s.cauchy_target,
        )
        if s.mutation
        else None
    )
    return Strategy(initializer, inertia, learning, mutation)


ALGORITHMS: dict[str, Callable[[SwarmSettings], Strategy]] = {
    "pso": _pso,
    "ldwpso": _ldwpso,
    "cpso": _cpso,
    "ipso": _ipso,
}


@dataclass
class SwarmResult:
    best_position: FloatArray  # (D,)
    best_cost: float
    history: list[float] = field(default_factory=list)  # best cost after each iteration
    evaluations: int = 0


def _inner_bounds(
    lower: FloatArray, upper: FloatArray, dt: type[np.floating]
) -> tuple[NDArray[Any], NDArray[Any]]:
    """The bounds in the working dtype, rounded inwards (never outside the float64 box)."""
    low = lower.astype(dt)
    high = upper.astype(dt)
    low = np.where(low.astype(np.float64) < lower, np.nextafter(low, dt(np.inf)), low)
    high = np.where(high.astype(np.float64) > upper, np.nextafter(high, dt(-np.inf)), high)
    return low, high


class _Leader:
    """The global best (D,) and its cost; `rows` is the best repeated for each of the N
    particles (refreshed only when the best moves)."""

    def __init__(self, best: NDArray[Any], value: float, shape: tuple[int, int]) -> None:
        self.best, self.value = best, value
        self._rows = np.empty(shape, best.dtype)
        self._stale = True

    def offer(self, candidate: NDArray[Any], value: float) -> None:
        if value < self.value:
            self.best, self.value = candidate.copy(), value
            self._stale = True

    @property
    def rows(self) -> NDArray[Any]:
        if self._stale:
            self._rows[...] = self.best
            self._stale = False
        return self._rows


def _accept_mutants(
    mutants: NDArray[Any],
    mutant_values: FloatArray,
    parents: NDArray[np.intp] | None,
    best_positions: NDArray[Any],
    best_values: FloatArray,
) -> None:
    """Greedy replacement of the personal bests the (m, D) mutants came from (target
    "personal"; copies of the global best only compete for the global best)."""
    if parents is None:
        return
    better = mutant_values < best_values[parents]
    best_positions[parents[better]] = mutants[better]
    best_values[parents[better]] = mutant_values[better]


@dataclass(eq=False)  # holds arrays
class _Swarm:
    """The engine's working state, all (N, D) in the working dtype unless noted: `batch` is
    the swarm followed by the m mutants (the cost's one input), `positions` its first N rows;
    `low`/`high` and `v_low`/`v_high` the position and velocity bounds as full arrays."""

    batch: NDArray[Any]
    velocities: NDArray[Any]
    low: NDArray[Any]
    high: NDArray[Any]
    v_low: NDArray[Any]
    v_high: NDArray[Any]
    best_positions: NDArray[Any]
    best_values: FloatArray  # (N,)
    leader: _Leader
    count: int

    @property
    def positions(self) -> NDArray[Any]:
        return self.batch[: self.count]

    @property
    def mutants(self) -> NDArray[Any]:
        return self.batch[self.count :]


def _start(
    cost: CostFunction,
    lower: FloatArray,
    upper: FloatArray,
    strategy: Strategy,
    settings: SwarmSettings,
    rng: np.random.Generator,
    seed_positions: FloatArray | None,
) -> _Swarm:
    """Initial positions (the first of them replaced by the seeds), velocities and bests."""
    count = settings.particles
    dt = np.float32 if settings.precision == "float32" else np.float64
    mutation = strategy.mutation
    extra = mutation.mutant_count(count) if mutation is not None else 0
    batch: NDArray[Any] = np.empty((count + extra, lower.size), dt)
    positions = batch[:count]
    positions[...] = strategy.initializer(rng, lower, upper, count)
    if seed_positions is not None and len(seed_positions):
        seeds = np.clip(np.asarray(seed_positions, dtype=np.float64)[:count], lower, upper)
        positions[: len(seeds)] = seeds
    # Bounds as full (N, D) arrays: element-wise ops without broadcasting are about 2x faster.
    low, high = (
        np.broadcast_to(b, positions.shape).copy() for b in _inner_bounds(lower, upper, dt)
    )
    np.clip(positions, low, high, out=positions)
    v_max: NDArray[Any] = (settings.velocity_fraction * (upper - lower)).astype(dt)
    velocities: NDArray[Any] = rng.random(positions.shape, dtype=dt)
    velocities *= 2.0
    velocities -= 1.0
    velocities *= v_max * dt(settings.initial_velocity_fraction)
    v_high = np.broadcast_to(v_max, positions.shape).copy()
    values = np.asarray(cost(positions), dtype=np.float64)
    leader = int(np.argmin(values))
    return _Swarm(
        batch=batch,
        velocities=velocities,
        low=low,
        high=high,
        v_low=-v_high,
        v_high=v_high,
        best_positions=positions.copy(),
        best_values=values.copy(),
        leader=_Leader(positions[leader].copy(), float(values[leader]), positions.shape),
        count=count,
    )


def _fly(
    swarm: _Swarm,
    inertia: float,
    scaled: NDArray[Any],
    buffer: NDArray[Any],
) -> None:
    """One velocity and position update, in place: v = w v + c1 r1 (p - x) + c2 r2 (g - x),
    clamped; x += v (`scaled` holds c1 r1 and c2 r2; `buffer` is scratch)."""
    positions, velocities = swarm.positions, swarm.velocities
    velocities *= inertia
    np.subtract(swarm.best_positions, positions, out=buffer)
    buffer *= scaled[0]
    velocities += buffer
    np.subtract(swarm.leader.rows, positions, out=buffer)
    buffer *= scaled[1]
    velocities += buffer
    np.minimum(velocities, swarm.v_high, out=velocities)
    np.maximum(velocities, swarm.v_low, out=velocities)
    positions += velocities


def _keep_bests(swarm: _Swarm, batch_values: FloatArray, parents: NDArray[np.intp] | None) -> None:
    """Update the personal bests from the swarm's values, let the mutants compete, and offer
    the leader the best of them."""
    count = swarm.count
    values = batch_values[:count]
    improved = np.flatnonzero(values < swarm.best_values)
    swarm.best_positions[improved] = swarm.positions[improved]
    swarm.best_values[improved] = values[improved]
    extra = swarm.batch.shape[0] - count
    if extra:
        _accept_mutants(
            swarm.mutants, batch_values[count:], parents, swarm.best_positions, swarm.best_values
        )
    leader = int(np.argmin(swarm.best_values))
    swarm.leader.offer(swarm.best_positions[leader], float(swarm.best_values[leader]))
    if extra and parents is None:
        pick = int(np.argmin(batch_values[count:]))
        swarm.leader.offer(swarm.batch[count + pick], float(batch_values[count + pick]))


def run_swarm(
    cost: CostFunction,
    lower: FloatArray,
    upper: FloatArray,
    strategy: Strategy,
    settings: SwarmSettings,
    rng: np.random.Generator,
    *,
    seed_positions: FloatArray | None = None,
    progress: Progress | None = None,
    on_leader: LeaderSink | None = None,
) -> SwarmResult:
    """Minimise `cost` ((N, D) -> (N,)) over the box [lower, upper] (each (D,)).

    The swarm's state is float32 (`settings.precision`), and so are the positions `cost`
    receives (the swarm and its Cauchy mutants in one (N + m, D) call; `cost` must not
    modify them). `seed_positions` ((m, D), m <= N) replace the first m initial particles.
    `progress(iteration, iterations, best_cost)` is called after every iteration; whatever it
    raises propagates (that is how a caller cancels). `on_leader(best_position)` is called just
    before it (the (D,) position is the swarm's own buffer: copy what you keep)."""
    count, total = settings.particles, settings.iterations
    if count < 1 or total < 1:
        raise ValueError("particles and iterations must be at least 1")
    swarm = _start(cost, lower, upper, strategy, settings, rng, seed_positions)
    mutation = strategy.mutation
    history: list[float] = []
    inertia = [strategy.inertia(k, total) for k in range(total)]
    learning = [strategy.learning(k, total) for k in range(total)]
    buffer = np.empty_like(swarm.positions)
    scaled = np.empty((2, *swarm.positions.shape), swarm.batch.dtype)  # c1 r1 and c2 r2
    for k in range(total):
        rng.random(out=scaled, dtype=swarm.batch.dtype)
        scaled[0] *= learning[k][0]
        scaled[1] *= learning[k][1]
        drawn = mutation.draw(rng, k, total, lower, upper, count) if mutation else None
        _fly(swarm, inertia[k], scaled, buffer)
        parents = drawn.parents if drawn is not None else None
        if mutation is not None and drawn is not None and mutation.form == "literal":
            mutation.apply_literal(swarm.positions, drawn.steps, k + 1, total)
        np.minimum(swarm.positions, swarm.high, out=swarm.positions)
        np.maximum(swarm.positions, swarm.low, out=swarm.positions)
        if swarm.mutants.shape[0] and mutation is not None and drawn is not None:
            base = swarm.best_positions[parents] if parents is not None else swarm.leader.best
            mutation.apply_notes(base, drawn.steps, lower, upper, out=swarm.mutants)
        _keep_bests(swarm, np.asarray(cost(swarm.batch), dtype=np.float64), parents)
        history.append(swarm.leader.value)
        if on_leader is not None:
            on_leader(swarm.leader.best)
        if progress is not None:
            progress(k + 1, total, swarm.leader.value)
    evaluations = swarm.batch.shape[0] * total + count
    return SwarmResult(
        swarm.leader.best.astype(np.float64), swarm.leader.value, history, evaluations
    )
