"""Smoothing: a spline through start, nodes and goal, sampled densely (scipy)."""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import CubicSpline, PchipInterpolator

from gcs_planner.planning.geometry import densify

FloatArray = NDArray[np.float64]
SmoothingKind = Literal["cubic", "pchip", "none"]


def smooth_path(points: FloatArray, max_step_m: float, kind: SmoothingKind = "cubic") -> FloatArray:
    """(M, 3) polyline -> (M', 3) dense path through every input point, samples at most
    `max_step_m` apart. The spline is parametrised by cumulative 3-D chord length; "cubic" is a
    natural cubic spline, "pchip" a shape-preserving one, "none" the densified polyline."""
    if max_step_m <= 0:
        raise ValueError("max_step_m must be positive")
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    keep = np.concatenate([[True], steps > 1e-9])
    points = points[keep]
    if kind == "none" or points.shape[0] < 3:
        return densify(points, max_step_m)
    chord = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    spline: CubicSpline | PchipInterpolator
    if kind == "cubic":
        spline = CubicSpline(chord, points, axis=0, bc_type="natural")
    else:
        spline = PchipInterpolator(chord, points, axis=0)
    count = max(int(np.ceil(chord[-1] / max_step_m)), 1)
    params = np.union1d(np.linspace(0.0, chord[-1], count + 1), chord)
    dense = np.asarray(spline(params), dtype=np.float64)
    dense[0], dense[-1] = points[0], points[-1]
    return densify(dense, max_step_m)
