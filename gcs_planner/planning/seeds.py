"""Seed sources: initial particles from outside the swarm (the particle layout of `cost`)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from gcs_planner.planning.problem import PlanningProblem

FloatArray = NDArray[np.float64]
# (problem, n_nodes, n_paths, rng) -> (n_paths, 3 * n_nodes) particles
SeedSource = Callable[[PlanningProblem, int, int, np.random.Generator], FloatArray]


def straight_line_seeds(
    problem: PlanningProblem, n_nodes: int, n_paths: int, rng: np.random.Generator
) -> FloatArray:
    """Nodes evenly spaced on the straight start-goal line at mid-band AGL, each path jittered
    sideways by up to 5 % of the line's length (a trivial fallback seed source)."""
    start, goal = problem.start_m[:2], problem.goal_m[:2]
    fractions = np.arange(1, n_nodes + 1) / (n_nodes + 1)
    line = start + fractions[:, None] * (goal - start)  # (n, 2)
    direction = goal - start
    normal = np.array([-direction[1], direction[0]])
    jitter = rng.uniform(-0.05, 0.05, (n_paths, 1, 1)) * normal
    xy = line[None, :, :] + jitter * np.sin(np.pi * fractions)[None, :, None]
    xy[..., 0] = np.clip(xy[..., 0], 0.0, problem.terrain.width_m)
    xy[..., 1] = np.clip(xy[..., 1], 0.0, problem.terrain.height_m)
    agl = np.full((n_paths, n_nodes, 1), 0.5 * (problem.min_agl_m + problem.max_agl_m))
    result: FloatArray = np.concatenate([xy, agl], axis=2).reshape(n_paths, 3 * n_nodes)
    return result
