"""A point-mass vehicle over WGS84: straight 3-D moves toward a target, no I/O.

Offsets between two positions are taken in the local tangent plane at their mean latitude (WGS84
meridian and prime-vertical radii): the vehicle re-aims at its target every step, so the flat
approximation never accumulates, and steps are short (metres). The flown line is straight in
3-D: horizontal speed is capped at the commanded speed and vertical speed at the climb or
descent rate, and the move is scaled so that both components arrive together.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

_WGS84_A_M = 6_378_137.0
_WGS84_E2 = 6.694_379_990_14e-3
_HEADING_MIN_SPEED_M_S = 0.1


def radii_m(lat_deg: float) -> tuple[float, float]:
    """(meridian, prime vertical) radii of curvature at a latitude, metres."""
    s = math.sin(math.radians(lat_deg))
    w = math.sqrt(1.0 - _WGS84_E2 * s * s)
    return _WGS84_A_M * (1.0 - _WGS84_E2) / w**3, _WGS84_A_M / w


def offset_m(
    lat_deg: float, lon_deg: float, to_lat_deg: float, to_lon_deg: float
) -> tuple[float, float]:
    """(north_m, east_m) from the first position to the second (local, for short distances)."""
    mid_deg = 0.5 * (lat_deg + to_lat_deg)
    meridian_m, prime_m = radii_m(mid_deg)
    d_lon = (to_lon_deg - lon_deg + 180.0) % 360.0 - 180.0
    north = math.radians(to_lat_deg - lat_deg) * meridian_m
    east = math.radians(d_lon) * prime_m * math.cos(math.radians(mid_deg))
    return north, east


def moved(lat_deg: float, lon_deg: float, north_m: float, east_m: float) -> tuple[float, float]:
    """The position `north_m`/`east_m` away from (lat_deg, lon_deg)."""
    meridian_m, prime_m = radii_m(lat_deg)
    lat = lat_deg + math.degrees(north_m / meridian_m)
    lon = lon_deg + math.degrees(east_m / (prime_m * math.cos(math.radians(lat_deg))))
    return lat, (lon + 180.0) % 360.0 - 180.0


def distance_m(lat_deg: float, lon_deg: float, to_lat_deg: float, to_lon_deg: float) -> float:
    north, east = offset_m(lat_deg, lon_deg, to_lat_deg, to_lon_deg)
    return math.hypot(north, east)


@dataclass
class Body:
    """Where the vehicle is and how it moves (velocity north/east/down, m/s)."""

    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    north_m_s: float = 0.0
    east_m_s: float = 0.0
    down_m_s: float = 0.0
    heading_deg: float = 0.0

    def stop(self) -> None:
        self.north_m_s = self.east_m_s = self.down_m_s = 0.0

    def fly_toward(
        self,
        target: tuple[float, float, float],
        speed_m_s: float,
        climb_m_s: float,
        descent_m_s: float,
        dt_s: float,
    ) -> float:
        """Move straight toward `target` (lat, lon, alt AMSL) for `dt_s`; the 3-D distance left."""
        lat, lon, alt = target
        north, east = offset_m(self.lat_deg, self.lon_deg, lat, lon)
        up = alt - self.alt_amsl_m
        horizontal = math.hypot(north, east)
        vertical_rate = climb_m_s if up > 0 else descent_m_s
        needed_s = max(horizontal / speed_m_s, abs(up) / vertical_rate)
        if needed_s <= dt_s or needed_s == 0.0:
            fraction = 1.0
            self.lat_deg, self.lon_deg, self.alt_amsl_m = lat, lon, alt
        else:
            fraction = dt_s / needed_s
            self.lat_deg, self.lon_deg = moved(
                self.lat_deg, self.lon_deg, north * fraction, east * fraction
            )
            self.alt_amsl_m += up * fraction
        self._set_velocity(north * fraction, east * fraction, up * fraction, dt_s)
        return math.sqrt(horizontal**2 + up**2) * (1.0 - fraction)

    def _set_velocity(self, north_m: float, east_m: float, up_m: float, dt_s: float) -> None:
        if dt_s <= 0:
            return
        self.north_m_s, self.east_m_s, self.down_m_s = north_m / dt_s, east_m / dt_s, -up_m / dt_s
        if math.hypot(self.north_m_s, self.east_m_s) > _HEADING_MIN_SPEED_M_S:
            self.heading_deg = math.degrees(math.atan2(self.east_m_s, self.north_m_s)) % 360.0
