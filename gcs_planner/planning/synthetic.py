"""Synthetic terrain: Gaussian peaks on a flat base, like the paper's experiments (seeded)."""

from __future__ import annotations

import numpy as np

from gcs_planner.planning.scenario import SyntheticSpec
from gcs_planner.planning.terrain import Terrain


def synthetic_terrain(spec: SyntheticSpec) -> Terrain:
    """Draw `spec.peaks` peaks with heights and widths uniform in the spec's ranges."""
    rng = np.random.default_rng(spec.seed)
    width_m = (spec.cols - 1) * spec.cell_size_m
    height_m = (spec.rows - 1) * spec.cell_size_m
    x_m = np.arange(spec.cols) * spec.cell_size_m
    y_m = (spec.rows - 1 - np.arange(spec.rows)) * spec.cell_size_m  # row 0 is north
    grid = np.full((spec.rows, spec.cols), spec.base_m, dtype=np.float64)
    for _ in range(spec.peaks):
        cx, cy = rng.uniform(0, width_m), rng.uniform(0, height_m)
        peak_m = rng.uniform(*spec.peak_height_m)
        sigma_m = rng.uniform(*spec.peak_sigma_m)
        gx = np.exp(-0.5 * ((x_m - cx) / sigma_m) ** 2)
        gy = np.exp(-0.5 * ((y_m - cy) / sigma_m) ** 2)
        grid += peak_m * np.outer(gy, gx)
    return Terrain(grid, spec.cell_size_m, spec.cell_size_m)
