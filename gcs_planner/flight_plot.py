"""The demo flight's figure (Agg): a top view over the terrain with the scenario's threats, the
pop-up threat, the first plan, the re-plan and the flown track, and the flown altitude over the
ground beneath it. Drawn in `gcs_planner.plotting`'s style (white halos, colours the `terrain`
colour map does not use, solid collision discs inside dashed danger rings).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.patheffects as patheffects
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch

from gcs_planner.planning.scenario import Scenario
from gcs_planner.planning.terrain import Terrain
from gcs_planner.plotting import PATH_COLOURS, TOPPED_COLOUR, UNBOUNDED_COLOUR
from gcs_planner.replan.conflict import Cylinder, FloatArray

POPUP_COLOUR = "#7b2cbf"
TRACK_COLOUR = "#ff7f0e"
_HALO = [patheffects.withStroke(linewidth=4.5, foreground="white")]
_LABEL_HALO = [patheffects.withStroke(linewidth=2.5, foreground="white")]


@dataclass(frozen=True)
class FlightPicture:
    """Paths and the track are local `(N, 3)` `[x_m, y_m, alt_amsl_m]`; `replan_at_m` is where
    the vehicle was when the pop-up threat appeared; None for what did not happen."""

    scenario: Scenario
    terrain: Terrain
    first_path_m: FloatArray
    popup: Cylinder | None
    replan_at_m: FloatArray | None
    replan_path_m: FloatArray | None
    track_m: FloatArray


def _zone(axes: Axes, threat: Cylinder, picture: FlightPicture, colour: str) -> None:
    uav = picture.scenario.uav
    centre = (threat.x_m, threat.y_m)
    axes.add_patch(Circle(centre, threat.radius_m + uav.diameter_m + uav.danger_margin_m,
                          fill=False, ls="--", ec="darkred"))  # fmt: skip
    axes.add_patch(Circle(centre, threat.radius_m + uav.diameter_m, fc=colour, ec="darkred",
                          alpha=0.7))  # fmt: skip


def _line(axes: Axes, path: FloatArray, **style: Any) -> Line2D:
    (line,) = axes.plot(path[:, 0], path[:, 1], path_effects=_HALO, **style)
    return line


def _zoom(axes: Axes, picture: FlightPicture, extent: tuple[float, float, float, float]) -> None:
    """Frame the flight: the paths, the track and the threats, with a margin, inside the DEM."""
    points = [picture.first_path_m[:, :2], picture.track_m[:, :2]]
    if picture.replan_path_m is not None:
        points.append(picture.replan_path_m[:, :2])
    xy = np.vstack(points)
    margin = 0.12 * max(float(np.ptp(xy[:, 0])), float(np.ptp(xy[:, 1])), 1000.0)
    low, high = xy.min(axis=0) - margin, xy.max(axis=0) + margin
    axes.set_xlim(max(extent[0], float(low[0])), min(extent[1], float(high[0])))
    axes.set_ylim(max(extent[2], float(low[1])), min(extent[3], float(high[1])))
    axes.set_aspect("equal")


def _top_view(axes: Axes, picture: FlightPicture) -> None:
    terrain, scenario = picture.terrain, picture.scenario
    extent = (-terrain.cell_x_m / 2, terrain.width_m + terrain.cell_x_m / 2,
              -terrain.cell_y_m / 2, terrain.height_m + terrain.cell_y_m / 2)  # fmt: skip
    image = axes.imshow(terrain.elevation_m, extent=extent, origin="upper", cmap="terrain")
    axes.figure.colorbar(image, ax=axes, shrink=0.7, label="elevation (m AMSL)")
    for t in scenario.threats:
        colour = UNBOUNDED_COLOUR if t.top_m is None else TOPPED_COLOUR
        _zone(axes, Cylinder(t.x_m, t.y_m, t.radius_m, t.top_m), picture, colour)
    handles: list[Any] = [
        Patch(fc=UNBOUNDED_COLOUR, ec="darkred", alpha=0.7, label="threat (no top)"),
        Patch(fc=TOPPED_COLOUR, ec="darkred", alpha=0.7, label="threat with a top"),
        Line2D([], [], ls="--", color="darkred", label="danger zone"),
    ]
    if picture.popup is not None:
        popup = picture.popup
        _zone(axes, popup, picture, POPUP_COLOUR)
        axes.annotate("pop-up", (popup.x_m - popup.radius_m, popup.y_m), xytext=(-4, 0),
                      textcoords="offset points", ha="right", va="center", fontsize=8,
                      weight="bold", color=POPUP_COLOUR, path_effects=_LABEL_HALO)  # fmt: skip
        handles.append(Patch(fc=POPUP_COLOUR, ec="darkred", alpha=0.7, label="pop-up threat"))
    handles.append(_line(axes, picture.first_path_m, lw=1.6, ls="--", color=PATH_COLOURS[0],
                         label="first plan", zorder=8))  # fmt: skip
    if picture.replan_path_m is not None:
        handles.append(_line(axes, picture.replan_path_m, lw=1.8, ls="--", color=PATH_COLOURS[1],
                             label="re-plan", zorder=8))  # fmt: skip
    if picture.track_m.shape[0] >= 2:
        handles.append(_line(axes, picture.track_m, lw=3.5, color=TRACK_COLOUR, alpha=0.9,
                             label="flown track", zorder=7))  # fmt: skip
    if picture.replan_at_m is not None:
        handles += axes.plot(*picture.replan_at_m[:2], "D", color=POPUP_COLOUR, mec="white",
                             ms=9, label="pop-up seen, re-planned here", zorder=9)  # fmt: skip
    handles += axes.plot(scenario.start.x_m, scenario.start.y_m, "o", color="lime", mec="black",
                         ms=9, label="start", zorder=9)  # fmt: skip
    handles += axes.plot(scenario.goal.x_m, scenario.goal.y_m, "*", color="gold", mec="black",
                         ms=15, label="goal", zorder=9)  # fmt: skip
    _zoom(axes, picture, extent)
    axes.set_xlabel("x east (m)")
    axes.set_ylabel("y north (m)")
    axes.set_title(f"{scenario.name}: the flight, re-planned in the air")
    axes.legend(handles=handles, loc="lower right", fontsize=6.5, framealpha=0.85)


def _profile(axes: Axes, picture: FlightPicture) -> None:
    track = picture.track_m
    if track.shape[0] < 2:
        axes.set_title("no track")
        return
    steps = np.hypot(*np.diff(track[:, :2], axis=0).T)
    along_km = np.concatenate([[0.0], np.cumsum(steps)]) / 1000.0
    ground = picture.terrain.height_at(track[:, 0], track[:, 1])
    axes.fill_between(along_km, ground, float(np.min(ground)) - 20.0, color="#8c6d46", alpha=0.5,
                      label="ground under the track")  # fmt: skip
    axes.plot(along_km, track[:, 2], color=TRACK_COLOUR, lw=1.8, label="flown altitude")
    if picture.replan_at_m is not None:
        nearest = int(np.argmin(np.hypot(*(track[:, :2] - picture.replan_at_m[:2]).T)))
        axes.axvline(float(along_km[nearest]), color=POPUP_COLOUR, ls=":", lw=1.5,
                     label="pop-up threat, re-planned")  # fmt: skip
    axes.set_xlabel("distance flown (km)")
    axes.set_ylabel("altitude (m AMSL)")
    axes.set_title("flown altitude over the ground")
    axes.legend(loc="best", fontsize=7)


def plot_flight(picture: FlightPicture, out: Path) -> None:
    """Write the flight's PNG to `out`."""
    figure = plt.figure(figsize=(14, 6.5))
    try:
        grid = figure.add_gridspec(1, 2, width_ratios=(1.25, 1.0))
        _top_view(figure.add_subplot(grid[0]), picture)
        _profile(figure.add_subplot(grid[1]), picture)
        figure.tight_layout()
        figure.savefig(out, format="png", dpi=110)
    finally:
        plt.close(figure)
