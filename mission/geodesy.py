"""Local ENU metres around an origin <-> WGS84 latitude/longitude (pymap3d), horizontally only.

Altitudes never go through ellipsoid height here: every altitude in this product is AMSL (as the
DEM and the autopilots use it) or relative to home/terrain, and is converted per frame by
`mission.frames`. The horizontal conversion is done on the surface at a fixed reference height
`ref_height_m` above the WGS84 ellipsoid (default 0):

    geodetic_to_enu(lat, lon) = the east/north components of the point (lat, lon, ref_height_m)
                                in the ENU frame at (origin_lat, origin_lon, ref_height_m)

and `enu_to_geodetic` is its exact inverse, found by a few fixed-point steps (the point at the
reference height sits below the tangent plane by about d^2 / 2R, 196 m at 50 km, and its normal
tilts by d / R; five corrections bring it below 1e-8 m). The planner's terrain grid
(metres east/north of the origin) is this plane, so a point keeps its local (x, y) whatever its
altitude. Round trip error is below 1e-7 m within 100 km; encoding to degE7 adds at most 5.6 mm
per axis.

Array shapes: any shape (scalars too); east/north/lat/lon broadcast together.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pymap3d
from numpy.typing import ArrayLike, NDArray

from mission.items import DEG_E7

FloatArray = NDArray[np.float64]
_FIXED_POINT_STEPS = 6
_EARTH_RADIUS_M = 6_371_000.0


def geodetic_to_enu(
    lat_deg: ArrayLike,
    lon_deg: ArrayLike,
    origin_lat_deg: float,
    origin_lon_deg: float,
    ref_height_m: float = 0.0,
) -> tuple[FloatArray, FloatArray]:
    """(lat, lon) in degrees -> (east_m, north_m) around the origin; same shapes as the input."""
    lat = np.asarray(lat_deg, dtype=np.float64)
    lon = np.asarray(lon_deg, dtype=np.float64)
    east, north, _ = pymap3d.geodetic2enu(
        lat,
        lon,
        np.full(np.broadcast(lat, lon).shape, ref_height_m),
        origin_lat_deg,
        origin_lon_deg,
        ref_height_m,
    )
    return np.asarray(east, dtype=np.float64), np.asarray(north, dtype=np.float64)


def enu_to_geodetic(
    east_m: ArrayLike,
    north_m: ArrayLike,
    origin_lat_deg: float,
    origin_lon_deg: float,
    ref_height_m: float = 0.0,
) -> tuple[FloatArray, FloatArray]:
    """(east_m, north_m) around the origin -> (lat, lon) in degrees; inverse of geodetic_to_enu."""
    east = np.asarray(east_m, dtype=np.float64)
    north = np.asarray(north_m, dtype=np.float64)
    east, north = np.broadcast_arrays(east, north)
    # Aim at an ENU point, read back where the point at the reference height under that
    # lat/lon lands, and move the aim by the horizontal miss (the Jacobian is ~identity).
    aim_east, aim_north = east.copy(), north.copy()
    aim_up = -(east**2 + north**2) / (2.0 * _EARTH_RADIUS_M)  # below the tangent plane
    lat = lon = np.zeros_like(east)
    for _ in range(_FIXED_POINT_STEPS):
        lat, lon, _height = pymap3d.enu2geodetic(
            aim_east, aim_north, aim_up, origin_lat_deg, origin_lon_deg, ref_height_m
        )
        got_east, got_north, aim_up = pymap3d.geodetic2enu(
            lat,
            lon,
            np.full(east.shape, ref_height_m),
            origin_lat_deg,
            origin_lon_deg,
            ref_height_m,
        )
        aim_east = aim_east + (east - got_east)
        aim_north = aim_north + (north - got_north)
    return np.asarray(lat, dtype=np.float64), np.asarray(lon, dtype=np.float64)


def quantize_e7(
    lat_deg: ArrayLike, lon_deg: ArrayLike
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Degrees -> degE7 integers, rounded to nearest (half to even) as `deg_to_e7` rounds."""
    lat = np.rint(np.asarray(lat_deg, dtype=np.float64) * DEG_E7).astype(np.int64)
    lon = np.rint(np.asarray(lon_deg, dtype=np.float64) * DEG_E7).astype(np.int64)
    return lat, lon


@dataclass(frozen=True, slots=True)
class LocalFrame:
    """The local ENU plane of a scenario: metres east/north of (origin_lat_deg, origin_lon_deg)."""

    origin_lat_deg: float
    origin_lon_deg: float
    ref_height_m: float = 0.0

    def __post_init__(self) -> None:
        if not -90.0 < self.origin_lat_deg < 90.0:
            raise ValueError(f"origin_lat_deg {self.origin_lat_deg} is outside (-90, 90)")
        if not -180.0 <= self.origin_lon_deg <= 180.0:
            raise ValueError(f"origin_lon_deg {self.origin_lon_deg} is outside [-180, 180]")

    def to_geodetic(self, east_m: ArrayLike, north_m: ArrayLike) -> tuple[FloatArray, FloatArray]:
        return enu_to_geodetic(
            east_m, north_m, self.origin_lat_deg, self.origin_lon_deg, self.ref_height_m
        )

    def to_local(self, lat_deg: ArrayLike, lon_deg: ArrayLike) -> tuple[FloatArray, FloatArray]:
        return geodetic_to_enu(
            lat_deg, lon_deg, self.origin_lat_deg, self.origin_lon_deg, self.ref_height_m
        )
