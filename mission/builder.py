"""Planned path -> mission: the fewest waypoints that stay close to the path and stay feasible.

The planner gives a dense smooth path `(M, 3)` `[x_m, y_m, alt_amsl_m]` in the local ENU plane
of the scenario origin. Waypoints are chosen among its points by refining Douglas-Peucker style
from the two ends: a leg between kept points a < b is split at the path point farthest from
the leg until

1. every path point between a and b is within `tolerance_m` of the leg the vehicle flies (for a
   straight leg this also bounds the leg's distance to the path: the path is continuous from a
   to b, so its projection covers the leg), and
2. `checker` passes on the polyline the vehicle actually flies: from the take-off point at its
   altitude (the first path point) through every waypoint, with the positions read back from
   the degE7 integers the items carry. In the terrain frame the legs follow the ground (height
   above ground interpolated along the leg), and that curve is what is checked and compared.
   When the whole polyline fails, the legs that fail on their own are split; if none fails on
   its own, every leg is split.

Neighbouring path points are never split further, so refinement ends at the smooth path itself,
which must pass the checker. A last pass drops every vertex whose two legs can merge into one
that still meets both conditions. Mission: home (seq 0, at the start, ground AMSL), take-off at the
start to the path's first altitude, optional DO_CHANGE_SPEED, the waypoints ending exactly at
the goal, then RTL / land at the goal / nothing.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from mission.frames import AltFrame, alt_in_frame, alt_to_amsl, mav_frame
from mission.geodesy import LocalFrame, quantize_e7
from mission.items import DEG_E7, MissionItem, renumber, to_float32
from mission.options import EndAction, MissionOptions
from mission.polyline import point_segment_distance, points_to_polyline_distance
from mission.profiles import MissionRuleError

FloatArray = NDArray[np.float64]
GroundFn = Callable[[FloatArray, FloatArray], FloatArray]
CheckerFn = Callable[[FloatArray], bool]


class MissionBuildError(ValueError):
    """The path cannot be turned into a mission with these options."""


@dataclass(frozen=True)
class Mission:
    """A built mission and what it was checked on.

    items: home at seq 0, then take-off, speed, waypoints, end. waypoints_local `(K, 3)`: the
    flown vertices `[x_m, y_m, alt_amsl_m]` from the take-off point to the goal. flown_local
    `(F, 3)`: the polyline that was checked (the vertices, or the terrain-following legs).
    path_indices: which path points became vertices. max_deviation_m: the largest distance of a
    path point from the flown polyline.
    """

    items: list[MissionItem]
    waypoints_local: FloatArray
    flown_local: FloatArray
    path_indices: tuple[int, ...]
    home_amsl_m: float
    alt_frame: AltFrame
    options: MissionOptions
    max_deviation_m: float


def build_mission(
    path_local: FloatArray,
    origin_lat_deg: float,
    origin_lon_deg: float,
    ground_amsl_m: GroundFn,
    checker: CheckerFn | None,
    options: MissionOptions,
) -> Mission:
    """Build the mission for a dense path `(M, 3)`; see the module docstring."""
    path = _validated(path_local)
    frame = options.frame
    local = LocalFrame(origin_lat_deg, origin_lon_deg)
    lat_deg, lon_deg = local.to_geodetic(path[:, 0], path[:, 1])
    lat_e7, lon_e7 = quantize_e7(lat_deg, lon_deg)
    flown_x, flown_y = local.to_local(lat_e7 / DEG_E7, lon_e7 / DEG_E7)
    vertices = np.column_stack([flown_x, flown_y, path[:, 2]])
    ground = np.asarray(ground_amsl_m(vertices[:, 0], vertices[:, 1]), dtype=np.float64)
    home_amsl_m = _home_altitude(float(ground[0]))
    # Altitudes as the items carry them (1 mm steps, float32 on the wire), and the vertices
    # flown at exactly those.
    z_m = np.round(alt_in_frame(path[:, 2], frame, home_amsl_m, ground), 3)
    z_m = z_m.astype(np.float32).astype(np.float64)
    vertices[:, 2] = alt_to_amsl(z_m, frame, home_amsl_m, ground)
    if checker is not None and not checker(path):
        raise MissionBuildError("the planned path itself does not pass the feasibility checker")
    legs = _Legs(path, vertices, ground, ground_amsl_m, frame, options.terrain_step_m)
    keep = _simplify(legs, options.tolerance_m, checker)
    items = _items(keep, lat_e7, lon_e7, z_m, ground, home_amsl_m, frame, options)
    if len(items) > options.max_items:
        raise MissionBuildError(
            f"the mission needs {len(items)} items, more than max_items {options.max_items}: "
            "raise tolerance_m or max_items"
        )
    try:
        options.profile.check_items(items)
    except MissionRuleError as exc:  # pragma: no cover - the layout above follows the rules
        raise MissionBuildError(str(exc)) from None
    flown = legs.flown(keep)
    deviation = float(points_to_polyline_distance(path, flown).max())
    return Mission(
        items=items,
        waypoints_local=vertices[keep],
        flown_local=flown,
        path_indices=tuple(keep),
        home_amsl_m=home_amsl_m,
        alt_frame=frame,
        options=options,
        max_deviation_m=deviation,
    )


def home_altitude_m(
    x_m: float, y_m: float, origin_lat_deg: float, origin_lon_deg: float, ground_amsl_m: GroundFn
) -> float:
    """The home altitude (AMSL) `build_mission` gives a path starting at local (x_m, y_m): the
    ground under the degE7 position of the start, to the millimetre, as float32 carries it.
    Rally points are uploaded relative to it."""
    local = LocalFrame(origin_lat_deg, origin_lon_deg)
    lat_deg, lon_deg = local.to_geodetic(np.array([x_m]), np.array([y_m]))
    lat_e7, lon_e7 = quantize_e7(lat_deg, lon_deg)
    flown_x, flown_y = local.to_local(lat_e7 / DEG_E7, lon_e7 / DEG_E7)
    ground = np.asarray(ground_amsl_m(np.atleast_1d(flown_x), np.atleast_1d(flown_y)))
    return _home_altitude(float(ground.reshape(-1)[0]))


def _home_altitude(ground_m: float) -> float:
    return to_float32(round(ground_m, 3), "home altitude")


class _Legs:
    """The flown legs between kept path points, and their distance to the smooth path."""

    def __init__(
        self,
        path: FloatArray,
        vertices: FloatArray,
        ground: FloatArray,
        ground_fn: GroundFn,
        frame: AltFrame,
        step_m: float,
    ) -> None:
        self.path, self.vertices, self.ground = path, vertices, ground
        self.ground_fn, self.frame, self.step_m = ground_fn, frame, step_m

    def leg(self, a: int, b: int) -> FloatArray:
        """The flown curve from kept point a to b: `(2, 3)`, or `(n, 3)` following terrain."""
        start, end = self.vertices[a], self.vertices[b]
        if self.frame is not AltFrame.TERRAIN:
            return np.stack([start, end])
        horizontal_m = float(np.hypot(*(end[:2] - start[:2])))
        t = np.linspace(0.0, 1.0, max(2, int(np.ceil(horizontal_m / self.step_m)) + 1))
        xy = start[:2] + t[:, None] * (end[:2] - start[:2])
        agl = (start[2] - self.ground[a]) + t * (
            (end[2] - self.ground[b]) - (start[2] - self.ground[a])
        )
        ground = np.asarray(self.ground_fn(xy[:, 0], xy[:, 1]), dtype=np.float64)
        ground[0], ground[-1] = self.ground[a], self.ground[b]
        return np.column_stack([xy, ground + agl])

    def flown(self, keep: list[int]) -> FloatArray:
        if self.frame is not AltFrame.TERRAIN:
            return self.vertices[keep]
        parts = [self.leg(a, b)[:-1] for a, b in itertools.pairwise(keep)]
        return np.concatenate([*parts, self.vertices[keep[-1]][None, :]])

    def worst(self, a: int, b: int) -> tuple[float, int]:
        """(largest distance between leg and path between a and b, where to split)."""
        inner = self.path[a : b + 1]
        if self.frame is not AltFrame.TERRAIN:
            distances = point_segment_distance(inner, self.vertices[a], self.vertices[b])
            deviation = float(distances.max())
        else:
            curve = self.leg(a, b)
            distances = points_to_polyline_distance(inner, curve)
            back = points_to_polyline_distance(curve, inner)
            deviation = max(float(distances.max()), float(back.max()))
        inner_distances = distances[1:-1]
        if inner_distances.size == 0 or float(inner_distances.max()) <= 0.0:
            return deviation, (a + b) // 2
        return deviation, a + 1 + int(np.argmax(inner_distances))


def _simplify(legs: _Legs, tolerance_m: float, checker: CheckerFn | None) -> list[int]:
    keep = [0, len(legs.path) - 1]
    worst: dict[tuple[int, int], tuple[float, int]] = {}  # legs do not change once computed
    leg_ok: dict[tuple[int, int], bool] = {}
    while True:
        pairs = list(itertools.pairwise(keep))
        splits = set()
        for pair in pairs:
            if pair[1] - pair[0] >= 2:
                if pair not in worst:
                    worst[pair] = legs.worst(*pair)
                deviation, index = worst[pair]
                if deviation > tolerance_m:
                    splits.add(index)
        if not splits and checker is not None and not checker(legs.flown(keep)):
            for pair in pairs:
                if pair not in leg_ok:
                    leg_ok[pair] = bool(checker(legs.leg(*pair)))
            failing = [pair for pair in pairs if not leg_ok[pair]]
            splits = {legs.worst(a, b)[1] for a, b in (failing or pairs) if b - a >= 2}
            if not splits:
                raise MissionBuildError(
                    "the flown legs fail the feasibility checker even between neighbouring "
                    "path points (in the terrain frame: the terrain-following legs)"
                )
        if not splits:
            return _prune(legs, keep, tolerance_m, checker, worst)
        keep = sorted(set(keep) | splits)


def _prune(
    legs: _Legs,
    keep: list[int],
    tolerance_m: float,
    checker: CheckerFn | None,
    worst: dict[tuple[int, int], tuple[float, int]],
) -> list[int]:
    """Drop each vertex whose two legs merge into one that keeps the tolerance and passes the
    checker: splitting at the worst point can leave vertices that are no longer needed."""
    pruned = list(keep)
    index = 1
    while index < len(pruned) - 1:
        pair = (pruned[index - 1], pruned[index + 1])
        if pair not in worst:
            worst[pair] = legs.worst(*pair)
        if worst[pair][0] <= tolerance_m and (checker is None or checker(legs.leg(*pair))):
            del pruned[index]
        else:
            index += 1
    if checker is not None and pruned != keep and not checker(legs.flown(pruned)):
        return keep  # the checker judges more than single legs: keep what passed as a whole
    return pruned


def _items(
    keep: list[int],
    lat_e7: NDArray[np.int64],
    lon_e7: NDArray[np.int64],
    z: FloatArray,
    ground: FloatArray,
    home_amsl_m: float,
    frame: AltFrame,
    options: MissionOptions,
) -> list[MissionItem]:
    mav = int(mav_frame(frame))
    takeoff_agl_m = float(alt_to_amsl(z[0], frame, home_amsl_m, ground[0])) - float(ground[0])
    if takeoff_agl_m < 0.0:
        raise MissionBuildError("the path starts below the ground: no take-off altitude")

    def at(index: int, item: MissionItem) -> MissionItem:
        return replace(item, x=int(lat_e7[index]), y=int(lon_e7[index]))

    home = at(0, MissionItem.home(0.0, 0.0, home_amsl_m))
    takeoff = at(0, MissionItem.takeoff(0.0, 0.0, float(z[0]), mav))
    items = [home, takeoff]
    if options.speed_m_s is not None:
        items.append(MissionItem.change_speed(options.speed_m_s))
    for index in keep[1:]:
        waypoint = MissionItem.waypoint(0.0, 0.0, float(z[index]), mav, options.acceptance_radius_m)
        items.append(at(index, waypoint))
    end = options.end_action
    if end is EndAction.RTL:
        items.append(MissionItem.return_to_launch(mav))
    elif end is EndAction.LAND:
        goal = keep[-1]
        ground_z = round(float(alt_in_frame(ground[goal], frame, home_amsl_m, ground[goal])), 3)
        items.append(at(goal, MissionItem.land(0.0, 0.0, mav, ground_z)))
    return renumber(items)


def _validated(path_local: FloatArray) -> FloatArray:
    path = np.asarray(path_local, dtype=np.float64)
    if path.ndim != 2 or path.shape[1] != 3:
        raise MissionBuildError(f"path_local must have shape (M, 3), got {path.shape}")
    if len(path) < 2:
        raise MissionBuildError("path_local needs at least 2 points (start and goal)")
    if not np.isfinite(path).all():
        raise MissionBuildError("path_local holds NaN or infinite values")
    return path
