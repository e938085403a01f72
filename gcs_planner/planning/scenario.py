"""The scenario file (JSON, version 1) as pydantic v2 models; `Scenario.model_json_schema()`.

Local frame: x east, y north, metres; the terrain grid's south-west cell centre is (0, 0).
`Threat.top_m` is the threat's top altitude AMSL (None: unbounded height). Altitudes of the start
and goal are given above ground (AGL). Use `parse_scenario` to turn any input into a `Scenario`
or a `ScenarioError` naming the field.

Every number is bounded to what makes physical sense (the bounds are in the JSON Schema), so no
magnitude can overflow the planner's arithmetic: positions within 10 000 km of the origin, cells
of 1 cm to 100 km, altitudes from 12 km below to 100 km above sea level, and no NaN or infinity.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    ValidationError,
    ValidationInfo,
    field_validator,
)

from gcs_planner.planning.defaults import MAX_SYNTHETIC_SIDE
from gcs_planner.planning.errors import ScenarioError

COORDINATE_LIMIT_M = 1e7  # |x|, |y| of positions: 10 000 km, beyond any one terrain
MIN_CELL_SIZE_M = 0.01
MAX_CELL_SIZE_M = 100_000.0
MIN_ALTITUDE_M = -12_000.0  # below the deepest ocean trench (AMSL)
MAX_ALTITUDE_M = 100_000.0  # the Karman line (AMSL), also the highest height above ground
MAX_RADIUS_M = 1e6
MAX_UAV_DIAMETER_M = 1000.0
MAX_WEIGHT = 1e6
MAX_SEED = 2**32 - 1

Coordinate = Annotated[float, Field(ge=-COORDINATE_LIMIT_M, le=COORDINATE_LIMIT_M)]
CellLength = Annotated[float, Field(ge=MIN_CELL_SIZE_M, le=MAX_CELL_SIZE_M)]
Altitude = Annotated[float, Field(ge=MIN_ALTITUDE_M, le=MAX_ALTITUDE_M)]
HeightAboveGround = Annotated[float, Field(ge=0.0, le=MAX_ALTITUDE_M)]
CellSize = Annotated[
    Annotated[CellLength, Tag("CellNumber")]
    | Annotated[tuple[CellLength, CellLength], Tag("CellPair")],
    Discriminator(lambda value: "CellPair" if isinstance(value, list | tuple) else "CellNumber"),
]
Weight = Annotated[float, Field(ge=0.0, le=MAX_WEIGHT)]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class Origin(_Model):
    """WGS84 position of local (0, 0)."""

    lat_deg: float = Field(ge=-90.0, le=90.0)
    lon_deg: float = Field(ge=-180.0, le=180.0)


class FileTerrain(_Model):
    """A DEM file (GeoTIFF, SRTM .hgt, ESRI .asc, .npy).

    A relative path resolves against the scenario file's folder. `cell_size_m` overrides what the
    file carries ([dx, dy] if not square)."""

    file: str = Field(min_length=1, max_length=4096)
    cell_size_m: CellSize | None = None


class GridTerrain(_Model):
    """An inline grid of elevations in metres AMSL, rows north to south."""

    grid_m: list[list[Altitude]] = Field(min_length=2)
    cell_size_m: CellSize

    @field_validator("grid_m")
    @classmethod
    def _shape(cls, grid: list[list[float]]) -> list[list[float]]:
        widths = {len(row) for row in grid}
        if len(widths) != 1 or widths.pop() < 2:
            raise ValueError("must be a rectangle of at least 2 x 2 elevations")
        return grid


class SyntheticSpec(_Model):
    """Gaussian peaks on a flat base (like the paper's experiments), drawn from `seed`."""

    rows: int = Field(default=200, ge=2, le=MAX_SYNTHETIC_SIDE)
    cols: int = Field(default=200, ge=2, le=MAX_SYNTHETIC_SIDE)
    cell_size_m: CellLength = 25.0
    base_m: Altitude = 0.0
    peaks: int = Field(default=8, ge=0, le=200)
    peak_height_m: tuple[HeightAboveGround, HeightAboveGround] = (100.0, 400.0)
    peak_sigma_m: tuple[
        Annotated[float, Field(ge=MIN_CELL_SIZE_M, le=MAX_RADIUS_M)],
        Annotated[float, Field(ge=MIN_CELL_SIZE_M, le=MAX_RADIUS_M)],
    ] = (200.0, 600.0)
    seed: int = Field(default=0, ge=0, le=MAX_SEED)

    @field_validator("peak_height_m", "peak_sigma_m")
    @classmethod
    def _range(cls, value: tuple[float, float]) -> tuple[float, float]:
        if not 0 <= value[0] <= value[1]:
            raise ValueError("must be [low, high] with 0 <= low <= high")
        return value


class SyntheticTerrain(_Model):
    synthetic: SyntheticSpec


class BuiltinTerrain(_Model):
    """matplotlib's bundled USGS DEM (Jacksboro fault), about 74.5 m x 92.8 m cells."""

    builtin: Literal["jacksboro"]


class StoredTerrain(_Model):
    """A terrain uploaded to the service, looked up by id."""

    id: str = Field(min_length=1, max_length=64)


_TERRAIN_KEYS = (
    ("file", "FileTerrain"),
    ("grid_m", "GridTerrain"),
    ("synthetic", "SyntheticTerrain"),
    ("builtin", "BuiltinTerrain"),
    ("id", "StoredTerrain"),
)


def _terrain_kind(value: Any) -> str | None:
    """Which terrain member a value means, from its distinguishing key."""
    for key, tag in _TERRAIN_KEYS:
        if isinstance(value, dict) and key in value:
            return tag
        if not isinstance(value, dict) and hasattr(value, key):
            return tag
    return None


TerrainSpec = Annotated[
    Annotated[FileTerrain, Tag("FileTerrain")]
    | Annotated[GridTerrain, Tag("GridTerrain")]
    | Annotated[SyntheticTerrain, Tag("SyntheticTerrain")]
    | Annotated[BuiltinTerrain, Tag("BuiltinTerrain")]
    | Annotated[StoredTerrain, Tag("StoredTerrain")],
    Discriminator(
        _terrain_kind,
        custom_error_type="terrain_kind",
        custom_error_message=(
            "must be one of {file, cell_size_m}, {grid_m, cell_size_m}, {synthetic}, "
            "{builtin: 'jacksboro'} or {id}"
        ),
    ),
]


class Endpoint(_Model):
    """Start or goal: local position and height above ground."""

    x_m: Coordinate
    y_m: Coordinate
    agl_m: HeightAboveGround


class Threat(_Model):
    """A vertical cylinder: centre, radius and top altitude AMSL (None: unbounded)."""

    x_m: Coordinate
    y_m: Coordinate
    radius_m: float = Field(gt=0, le=MAX_RADIUS_M)
    top_m: Altitude | None = None


class Uav(_Model):
    diameter_m: float = Field(ge=0, le=MAX_UAV_DIAMETER_M)
    danger_margin_m: float = Field(ge=0, le=MAX_RADIUS_M)
    min_agl_m: HeightAboveGround
    max_agl_m: float = Field(gt=0, le=MAX_ALTITUDE_M)
    # Steepest leg the UAV may fly, degrees from the horizontal (None: no limit).
    max_climb_deg: float | None = Field(default=None, gt=0, lt=90)
    max_descent_deg: float | None = Field(default=None, gt=0, lt=90)

    @field_validator("max_agl_m")
    @classmethod
    def _band(cls, value: float, info: ValidationInfo) -> float:
        low = info.data.get("min_agl_m")
        if low is not None and low >= value:
            raise ValueError("must be above min_agl_m")
        return value


class Rally(_Model):
    """A rally point: local position and height above ground (uploaded relative to home)."""

    x_m: Coordinate
    y_m: Coordinate
    agl_m: HeightAboveGround


MAX_BOUNDARY_VERTICES = 200  # an ArduPilot fence holds at most 255 items (84 on a Pixhawk)
MAX_RALLY_POINTS = 50
BoundaryVertex = tuple[Coordinate, Coordinate]  # [x_m, y_m]


class Weights(_Model):
    """Weights w1..w4 of eq. 7: length (m), threat (m), altitude std (m), smoothness (rad)."""

    length: Weight = 1.0
    threat: Weight = 1.0
    altitude: Weight = 1.0
    smoothness: Weight = 1.0


class Scenario(_Model):
    version: Literal[1]
    name: str = Field(min_length=1, max_length=200)
    origin: Origin
    terrain: TerrainSpec
    start: Endpoint
    goal: Endpoint
    threats: list[Threat] = []
    uav: Uav
    weights: Weights = Weights()
    # True: the goal may be the start's position (a loop back to it); otherwise refused.
    loiter: bool = False
    # The inclusion polygon [[x_m, y_m], ...] of the fence (default: the terrain's extent).
    boundary: (
        Annotated[list[BoundaryVertex], Field(min_length=3, max_length=MAX_BOUNDARY_VERTICES)]
        | None
    ) = None
    rally: Annotated[list[Rally], Field(max_length=MAX_RALLY_POINTS)] = []


FINITE_NUMBER = "must be a finite number"
_TYPE_PARTS = frozenset({"float", "int", "str", "bool", "none", "list", "dict", "tuple"})


def _field_path(location: tuple[int | str, ...]) -> str:
    """Pydantic's error location as "a.b[2].c", without union member and type tags."""
    path = ""
    for part in location:
        if isinstance(part, int):
            path += f"[{part}]"
        elif part[:1].isupper() or not part.isidentifier() or part in _TYPE_PARTS:
            continue
        else:
            path += f".{part}" if path else part
    return path or "scenario"


def scenario_error_from_validation(error: ValidationError) -> ScenarioError:
    """The first pydantic error as a ScenarioError with a dotted field path."""
    first = error.errors()[0]
    message = first["msg"].removeprefix("Value error, ")
    if first["type"] == "finite_number":
        message = FINITE_NUMBER
    return ScenarioError(_field_path(first["loc"]), message)


def parse_scenario(data: Any) -> Scenario:
    """Validate a decoded JSON object as a Scenario; raise ScenarioError naming the field."""
    if not isinstance(data, dict):
        raise ScenarioError("scenario", "must be a JSON object")
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        raise scenario_error_from_validation(exc) from None
