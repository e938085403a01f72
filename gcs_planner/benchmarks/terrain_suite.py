"""A generated suite of scenarios where the terrain, or the map edge, is the obstacle.

`terrain_suite(seed)` builds version-1 scenarios with inline grids (each parameter drawn from
`seed` within a range, so the suite is not one hand-tuned case): S-shaped canyons narrow (band
30-150 m AGL) and wide (a wider band), each with and without threats standing in them; a
plateau with cliffs in flat ground; lattices of single-cell spikes and of single-cell pits (a
narrow band); triangular ridges whose crests lie on cell columns, crossed square and at a slant
(climbs of about 40 deg); a wall of overlapping threats with one gap a few metres wider than the
UAV near the map edge, and the same wall closed (no path inside the map); rolling ridges with a
wide band; 3 x 3 and 2 x 2 grids.
Climbs and descents are limited to 35 deg (45 deg over the ridges), as a UAV's are: without a
limit a cliff is no obstacle to a leg that follows it exactly.

Each scenario carries a reference path `[x_m, y_m, alt_amsl_m]` built from its geometry (the
canyon floor, the detour round the plateau, a route along the free lanes, the ridges' crest and
valley lines, the gap): a known feasible path, so "best known" is never worse than it. It is
None where no path exists. The tests check every reference with the dense checker and the
exact leg check.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
Field = Callable[[FloatArray, FloatArray], FloatArray]  # (x_m, y_m) grids -> ground (m)


@dataclass(frozen=True, eq=False)  # holds arrays
class SuiteScenario:
    name: str
    data: dict[str, Any]  # the scenario (version 1)
    reference_m: FloatArray | None  # (M, 3) a feasible path; None: no path exists
    kind: str  # what the scenario probes


def _grid(cols: int, rows: int, cell_m: float, ground: Field) -> tuple[FloatArray, FloatArray]:
    """(rows, cols) grid, row 0 north, of `ground` at the cell centres; and the south-first
    grid (row 0 south) for lookups."""
    x = np.arange(cols) * cell_m
    y = np.arange(rows) * cell_m
    south_first = ground(x[None, :] + 0.0 * y[:, None], y[:, None] + 0.0 * x[None, :])
    return south_first[::-1].copy(), south_first


def _bilinear(south_first: FloatArray, cell_m: float, x: FloatArray, y: FloatArray) -> FloatArray:
    rows, cols = south_first.shape
    col = np.clip(x / cell_m, 0.0, cols - 1.0)
    row = np.clip(y / cell_m, 0.0, rows - 1.0)
    c0 = np.minimum(col.astype(int), cols - 2)
    r0 = np.minimum(row.astype(int), rows - 2)
    fx, fy = col - c0, row - r0
    g = south_first
    south = g[r0, c0] * (1 - fx) + g[r0, c0 + 1] * fx
    north = g[r0 + 1, c0] * (1 - fx) + g[r0 + 1, c0 + 1] * fx
    result: FloatArray = south * (1 - fy) + north * fy
    return result


def _scenario(
    name: str,
    grid: FloatArray,
    cell_m: float,
    start: tuple[float, float, float],
    goal: tuple[float, float, float],
    band: tuple[float, float],
    threats: list[tuple[float, float, float]] | None = None,
    max_climb_deg: float = 35.0,
) -> dict[str, Any]:
    return {
        "version": 1,
        "name": name,
        "origin": {"lat_deg": 0.0, "lon_deg": 0.0},
        "terrain": {"grid_m": np.round(grid, 3).tolist(), "cell_size_m": cell_m},
        "start": {"x_m": start[0], "y_m": start[1], "agl_m": start[2]},
        "goal": {"x_m": goal[0], "y_m": goal[1], "agl_m": goal[2]},
        "threats": [
            {"x_m": x, "y_m": y, "radius_m": r, "top_m": None} for x, y, r in threats or []
        ],
        "uav": {
            "diameter_m": 5.0,
            "danger_margin_m": 20.0,
            "min_agl_m": band[0],
            "max_agl_m": band[1],
            "max_climb_deg": max_climb_deg,
            "max_descent_deg": max_climb_deg,
        },
    }


def _at_agl(
    south_first: FloatArray, cell_m: float, xy: FloatArray, agl_m: FloatArray
) -> FloatArray:
    ground = _bilinear(south_first, cell_m, xy[:, 0], xy[:, 1])
    return np.column_stack([xy, ground + agl_m])


def _canyon(rng: np.random.Generator, wide: bool, threats: bool) -> SuiteScenario:
    cell = float(rng.choice([40.0, 50.0]))
    cols, rows = int(4400 // cell) + 1, int(2600 // cell) + 1
    width_m = float(rng.uniform(560.0, 640.0)) if wide else float(rng.uniform(190.0, 220.0))
    amplitude = float(rng.uniform(550.0, 650.0))
    climb_m = float(rng.uniform(100.0, 200.0))
    band = (50.0, 300.0) if wide else (30.0, 150.0)
    span = (cols - 1) * cell
    centre_y = 0.5 * (rows - 1) * cell
    phase = float(rng.uniform(-0.2, 0.2))

    def centre(x: FloatArray) -> FloatArray:
        result: FloatArray = centre_y + amplitude * np.sin(2 * math.pi * x / span + phase)
        return result

    def floor(x: FloatArray) -> FloatArray:
        result: FloatArray = climb_m * x / span
        return result

    def ground(x: FloatArray, y: FloatArray) -> FloatArray:
        # distance across the canyon, measured perpendicular to its centre line
        slope = 2 * math.pi * amplitude / span * np.cos(2 * math.pi * x / span + phase)
        across = np.abs(y - centre(x)) / np.sqrt(1.0 + slope**2)
        wall = np.clip((across - 0.5 * width_m) / cell, 0.0, 1.0)
        result: FloatArray = floor(x) + 500.0 * wall
        return result

    grid, south = _grid(cols, rows, cell, ground)
    x_path = np.linspace(2 * cell, span - 2 * cell, 400)
    y_path = centre(x_path)
    placed: list[tuple[float, float, float]] = []
    if threats:
        normal_sign = 1.0
        for share in (0.33, 0.67):
            xk = share * span
            radius = width_m / 6.0
            offset = 0.25 * width_m * normal_sign
            placed.append((float(xk), float(centre(np.array(xk)) + offset), radius))
            y_path = y_path - 0.3 * width_m * normal_sign * np.exp(
                -(((x_path - xk) / width_m) ** 2)
            )
            normal_sign = -normal_sign
    xy = np.column_stack([x_path, y_path])
    agl = np.full(xy.shape[0], 0.5 * (band[0] + band[1]))
    reference = _at_agl(south, cell, xy, agl)
    name = f"canyon-{'wide' if wide else 'narrow'}{'-threats' if threats else ''}"
    start = (float(xy[0, 0]), float(xy[0, 1]), float(agl[0]))
    goal = (float(xy[-1, 0]), float(xy[-1, 1]), float(agl[-1]))
    data = _scenario(name, grid, cell, start, goal, band, placed)
    return SuiteScenario(name, data, reference, "canyon")


def _plateau(rng: np.random.Generator) -> SuiteScenario:
    cell = 50.0
    cols, rows = 101, 61
    height = float(rng.uniform(250.0, 350.0))
    x0, x1 = 1700.0 + 50.0 * rng.integers(0, 4), 3300.0 - 50.0 * rng.integers(0, 4)
    y0, y1 = 900.0 + 50.0 * rng.integers(0, 4), 2100.0 - 50.0 * rng.integers(0, 4)

    def ground(x: FloatArray, y: FloatArray) -> FloatArray:
        inside = (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
        result: FloatArray = np.where(inside, height, 0.0)
        return result

    grid, south = _grid(cols, rows, cell, ground)
    band = (30.0, 150.0)
    pad = 1.3 * cell
    xy = np.array([[300.0, 1500.0], [x0 - pad, y1 + pad], [x1 + pad, y1 + pad], [4700.0, 1500.0]])
    reference = _at_agl(south, cell, xy, np.full(4, 90.0))
    data = _scenario(
        "plateau-cliffs", grid, cell, (300.0, 1500.0, 90.0), (4700.0, 1500.0, 90.0), band
    )
    return SuiteScenario("plateau-cliffs", data, reference, "plateau")


def _point_lattice(rng: np.random.Generator, pits: bool) -> SuiteScenario:
    cell = 50.0
    period = 4
    cols, rows = 73, 41
    depth = -200.0 if pits else 200.0

    def ground(x: FloatArray, y: FloatArray) -> FloatArray:
        c, r = np.rint(x / cell).astype(int), np.rint(y / cell).astype(int)
        hit = (c % period == 2) & (r % period == 2) & (c > 4) & (c < cols - 5)
        result: FloatArray = np.where(hit, depth, 0.0)
        return result

    grid, south = _grid(cols, rows, cell, ground)
    band = (20.0, 80.0)
    lane_a = float(period * cell * rng.integers(2, 4))  # rows 0 mod 4 are free lanes
    lane_b = lane_a + period * cell * int(rng.integers(2, 4))
    cross_x = period * cell * (cols // (2 * period))
    xy = np.array(
        [[cell, lane_a], [cross_x, lane_a], [cross_x, lane_b], [(cols - 2) * cell, lane_b]]
    )
    reference = _at_agl(south, cell, xy, np.full(4, 50.0))
    name = "pit-lattice" if pits else "spike-lattice"
    data = _scenario(
        name, grid, cell, (cell, lane_a, 50.0), ((cols - 2) * cell, lane_b, 50.0), band
    )
    return SuiteScenario(name, data, reference, "lattice")


def _ridges(rng: np.random.Generator, slanted: bool) -> SuiteScenario:
    cell = 100.0
    cols, rows = 41, 21
    crest = float(rng.uniform(85.0, 90.0))  # over one 100 m cell: climbs of 40-42 deg
    first, count = 12, 6  # ridges between columns 12 and 24

    def ground(x: FloatArray, y: FloatArray) -> FloatArray:
        c = np.rint(x / cell).astype(int)
        ridge = (c >= first + 1) & (c <= first + 2 * count - 1) & ((c - first) % 2 == 1)
        result: FloatArray = np.where(ridge, crest, 0.0) + 0.0 * y
        return result

    grid, south = _grid(cols, rows, cell, ground)
    band = (30.0, 100.0)
    y_start = 1000.0 - (400.0 if slanted else 0.0)
    y_goal = 1000.0 + (400.0 if slanted else 0.0)
    x_start, x_goal = 200.0, (cols - 3) * cell
    columns = np.arange(first, first + 2 * count + 1) * cell
    share = (columns - x_start) / (x_goal - x_start)
    xy = np.column_stack(
        [
            np.r_[x_start, columns, x_goal],
            np.r_[y_start, y_start + share * (y_goal - y_start), y_goal],
        ]
    )
    reference = _at_agl(south, cell, xy, np.full(xy.shape[0], 65.0))
    name = "ridges-slanted" if slanted else "ridges-square"
    start, goal = (x_start, y_start, 65.0), (x_goal, y_goal, 65.0)
    data = _scenario(name, grid, cell, start, goal, band, max_climb_deg=45.0)
    return SuiteScenario(name, data, reference, "kinks")


def _threat_wall(rng: np.random.Generator, closed: bool) -> SuiteScenario:
    cell = 50.0
    cols, rows = 49, 41
    height_m = (rows - 1) * cell
    radius, diameter = 100.0, 5.0
    gap_y = height_m - float(rng.uniform(130.0, 200.0))  # near the northern edge
    spacing = 2 * radius + (0.0 if closed else diameter + 6.0)  # edge to edge: D + 6 m
    wall_x = 1200.0
    # overlapping collision zones from beyond the southern edge to beyond the northern one
    centres = [gap_y - 0.5 * spacing - i * 180.0 for i in range(20)]
    centres = [y for y in centres if y > -radius]
    centres += [gap_y + 0.5 * spacing + i * 180.0 for i in range(3)]
    centres = [y for y in centres if y < height_m + radius]
    threats = [(wall_x, float(y), radius) for y in centres]
    grid, south = _grid(cols, rows, cell, lambda x, y: 10.0 + 0.0 * x * y)
    start, goal = (300.0, 900.0, 100.0), (2100.0, 1100.0, 100.0)
    reference = None
    if not closed:
        # straight through the gap, square to the wall: 0.5 m from both collision zones
        xy = np.array(
            [[300.0, 900.0], [wall_x - 300.0, gap_y], [wall_x + 300.0, gap_y], [2100.0, 1100.0]]
        )
        reference = _at_agl(south, cell, xy, np.full(4, 100.0))
    name = "threat-wall-closed" if closed else "threat-wall-gap"
    data = _scenario(name, grid, cell, start, goal, (50.0, 200.0), threats)
    return SuiteScenario(name, data, reference, "map-edge")


def _rolling(rng: np.random.Generator) -> SuiteScenario:
    cell = 50.0
    cols, rows = 121, 61
    amplitude = float(rng.uniform(280.0, 320.0))
    wavelength = float(rng.uniform(1300.0, 1700.0))

    def ground(x: FloatArray, y: FloatArray) -> FloatArray:
        result: FloatArray = amplitude * 0.5 * (1 - np.cos(2 * math.pi * (x - 300.0) / wavelength))
        result = result * (1.0 + 0.1 * np.sin(y / 700.0))
        return result

    grid, south = _grid(cols, rows, cell, ground)
    band = (50.0, 400.0)
    xy = np.column_stack([np.linspace(300.0, 5700.0, 109), np.linspace(1200.0, 1800.0, 109)])
    reference = _at_agl(south, cell, xy, np.full(xy.shape[0], 225.0))
    data = _scenario(
        "rolling-ridges", grid, cell, (300.0, 1200.0, 225.0), (5700.0, 1800.0, 225.0), band
    )
    return SuiteScenario("rolling-ridges", data, reference, "rolling")


def _tiny(rng: np.random.Generator, size: int) -> SuiteScenario:
    cell = 100.0
    grid = rng.uniform(0.0, 20.0, (size, size))
    south = grid[::-1].copy()
    far = (size - 1) * cell
    start_xy, goal_xy = (0.1 * far, 0.2 * far), (0.9 * far, 0.8 * far)
    xy = np.array([start_xy, goal_xy])
    band = (40.0, 160.0)
    reference = _at_agl(south, cell, xy, np.full(2, 100.0))
    name = f"tiny-{size}x{size}"
    data = _scenario(name, grid, cell, (*start_xy, 100.0), (*goal_xy, 100.0), band)
    return SuiteScenario(name, data, reference, "tiny")


def terrain_suite(seed: int = 0) -> list[SuiteScenario]:
    """The suite, its parameters drawn from `seed` (the same seed, the same suite)."""
    rng = np.random.default_rng(seed)
    return [
        _canyon(rng, wide=False, threats=False),
        _canyon(rng, wide=False, threats=True),
        _canyon(rng, wide=True, threats=False),
        _canyon(rng, wide=True, threats=True),
        _plateau(rng),
        _point_lattice(rng, pits=False),
        _point_lattice(rng, pits=True),
        _ridges(rng, slanted=False),
        _ridges(rng, slanted=True),
        _threat_wall(rng, closed=False),
        _threat_wall(rng, closed=True),
        _rolling(rng),
        _tiny(rng, 3),
        _tiny(rng, 2),
    ]
