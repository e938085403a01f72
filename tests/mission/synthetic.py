"""A small synthetic world for builder tests: smooth terrain, disc threats, a sampling checker.

The checker is the test's own (mission/ may not import the planner): a polyline passes when
every point sampled along it (2 m steps) is inside the height band above ground and outside
every threat disc (vertical cylinders).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class World:
    amplitude_m: float = 30.0
    base_m: float = 100.0
    wavelength_x_m: float = 300.0
    wavelength_y_m: float = 400.0
    min_agl_m: float = 20.0
    max_agl_m: float = 150.0
    discs: list[tuple[float, float, float]] = field(default_factory=list)  # (x, y, radius)
    step_m: float = 2.0

    def ground(self, x: FloatArray, y: FloatArray) -> FloatArray:
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        return np.asarray(
            self.base_m
            + self.amplitude_m * np.sin(x / self.wavelength_x_m) * np.cos(y / self.wavelength_y_m),
            dtype=np.float64,
        )

    def violations(self, polyline: FloatArray) -> int:
        points = sample(polyline, self.step_m)
        agl = points[:, 2] - self.ground(points[:, 0], points[:, 1])
        bad = (agl < self.min_agl_m) | (agl > self.max_agl_m)
        for cx, cy, radius in self.discs:
            bad |= np.hypot(points[:, 0] - cx, points[:, 1] - cy) < radius
        return int(bad.sum())

    def checker(self, polyline: FloatArray) -> bool:
        return self.violations(polyline) == 0


def sample(polyline: FloatArray, step_m: float) -> FloatArray:
    """Points along a polyline `(K, 3)` at most `step_m` apart, the vertices included."""
    polyline = np.asarray(polyline, dtype=np.float64)
    parts = [polyline[:1]]
    for start, end in itertools.pairwise(polyline):
        count = max(2, int(np.ceil(np.linalg.norm(end - start) / step_m)) + 1)
        t = np.linspace(0.0, 1.0, count)[1:, None]
        parts.append(start + t * (end - start))
    return np.concatenate(parts)


def terrain_following(vertices: FloatArray, world: World, step_m: float) -> FloatArray:
    """What a vehicle flies between terrain-frame waypoints: AGL interpolated, ground followed."""
    parts = []
    for start, end in itertools.pairwise(vertices):
        count = max(2, int(np.ceil(np.hypot(*(end[:2] - start[:2])) / step_m)) + 1)
        t = np.linspace(0.0, 1.0, count)
        xy = start[:2] + t[:, None] * (end[:2] - start[:2])
        agl_start = start[2] - world.ground(start[0], start[1])
        agl_end = end[2] - world.ground(end[0], end[1])
        alt = world.ground(xy[:, 0], xy[:, 1]) + agl_start + t * (agl_end - agl_start)
        parts.append(np.column_stack([xy, alt])[:-1])
    parts.append(vertices[-1:])
    return np.concatenate(parts)
