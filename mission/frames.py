"""Altitude frames: what an item's `z` means, and converting AMSL altitudes to and from it.

- `relative`: MAV_FRAME_GLOBAL_RELATIVE_ALT_INT (6), metres above home (home is at ground level
  at the take-off point, so this is height above the take-off ground);
- `amsl`: MAV_FRAME_GLOBAL_INT (5), metres above mean sea level, as the DEM gives ground heights;
- `terrain`: MAV_FRAME_GLOBAL_TERRAIN_ALT_INT (11), metres above the ground under the vehicle.
  Between two terrain-frame waypoints the autopilot follows the ground (ArduPilot interpolates
  the height above terrain, with its own terrain database, which may differ from our DEM).

Files also hold the float-position variants 0 (AMSL), 3 (relative) and 10 (terrain):
`alt_frame_of` maps both families.
"""

from __future__ import annotations

from enum import StrEnum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mission.items import Frame


class AltitudeFrameError(ValueError):
    """An altitude frame is unknown, or an autopilot does not fly it."""


class AltFrame(StrEnum):
    RELATIVE = "relative"
    AMSL = "amsl"
    TERRAIN = "terrain"


MAV_FRAMES: dict[AltFrame, Frame] = {
    AltFrame.RELATIVE: Frame.GLOBAL_RELATIVE_ALT_INT,
    AltFrame.AMSL: Frame.GLOBAL_INT,
    AltFrame.TERRAIN: Frame.GLOBAL_TERRAIN_ALT_INT,
}
_FROM_MAV: dict[int, AltFrame] = {
    Frame.GLOBAL: AltFrame.AMSL,
    Frame.GLOBAL_INT: AltFrame.AMSL,
    Frame.GLOBAL_RELATIVE_ALT: AltFrame.RELATIVE,
    Frame.GLOBAL_RELATIVE_ALT_INT: AltFrame.RELATIVE,
    Frame.GLOBAL_TERRAIN_ALT: AltFrame.TERRAIN,
    Frame.GLOBAL_TERRAIN_ALT_INT: AltFrame.TERRAIN,
}


def parse_alt_frame(name: str | AltFrame) -> AltFrame:
    """'relative' / 'amsl' / 'terrain' -> AltFrame; AltitudeFrameError naming the choices."""
    try:
        return AltFrame(str(name).strip().lower())
    except ValueError:
        choices = ", ".join(frame.value for frame in AltFrame)
        raise AltitudeFrameError(
            f"alt_frame {name!r} is not an altitude frame (choose {choices})"
        ) from None


def mav_frame(frame: AltFrame) -> Frame:
    """The MAV_FRAME (INT variant) the product writes for an altitude frame."""
    return MAV_FRAMES[frame]


def alt_frame_of(mav_frame_value: int) -> AltFrame | None:
    """The altitude frame of a MAV_FRAME value, or None for frames without a global altitude."""
    return _FROM_MAV.get(int(mav_frame_value))


def alt_in_frame(
    alt_amsl_m: ArrayLike, frame: AltFrame, home_amsl_m: float, ground_amsl_m: ArrayLike
) -> NDArray[np.float64]:
    """AMSL altitudes -> `z` in `frame`. `ground_amsl_m` is the ground under each point."""
    alt = np.asarray(alt_amsl_m, dtype=np.float64)
    if frame is AltFrame.AMSL:
        return alt.copy()
    if frame is AltFrame.RELATIVE:
        return alt - home_amsl_m
    return alt - np.asarray(ground_amsl_m, dtype=np.float64)


def alt_to_amsl(
    z_m: ArrayLike, frame: AltFrame, home_amsl_m: float, ground_amsl_m: ArrayLike
) -> NDArray[np.float64]:
    """`z` in `frame` -> AMSL altitudes; the inverse of `alt_in_frame`."""
    z = np.asarray(z_m, dtype=np.float64)
    if frame is AltFrame.AMSL:
        return z.copy()
    if frame is AltFrame.RELATIVE:
        return z + home_amsl_m
    return z + np.asarray(ground_amsl_m, dtype=np.float64)
