"""The scenario file (JSON, version 1) as pydantic v2 models; `Scenario.model_json_schema()`.

Local frame: x east, y north, metres; the terrain grid's south-west cell centre is (0, 0).
`Threat.top_m` is the threat's top altitude AMSL (None: unbounded height). Altitudes of the start
and goal are given above ground (AGL). Use `parse_scenario` to turn any input into a `Scenario`
or a `ScenarioError` naming the field.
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

from gcs_planner.planning.errors import ScenarioError

CellSize = float | tuple[float, float]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


def _check_cell_size(value: CellSize | None) -> CellSize | None:
    if value is None:
        return None
    sizes = (value,) if isinstance(value, float | int) else value
    for size in sizes:
        if not size > 0:
            raise ValueError("cell sizes must be positive numbers of metres")
    return value


class Origin(_Model):
    """WGS84 position of local (0, 0)."""

    lat_deg: float = Field(ge=-90.0, le=90.0)
    lon_deg: float = Field(ge=-180.0, le=180.0)


class FileTerrain(_Model):
    """A DEM file (GeoTIFF, SRTM .hgt, ESRI .asc, .npy).

    A relative path resolves against the scenario file's folder. `cell_size_m` overrides what the
    file carries ([dx, dy] if not square)."""

    file: str = Field(min_length=1)
    cell_size_m: CellSize | None = None

    _sizes = field_validator("cell_size_m")(_check_cell_size)


class GridTerrain(_Model):
    """An inline grid of elevations in metres AMSL, rows north to south."""

    grid_m: list[list[float]] = Field(min_length=2)
    cell_size_m: CellSize

    _sizes = field_validator("cell_size_m")(_check_cell_size)

    @field_validator("grid_m")
    @classmethod
    def _shape(cls, grid: list[list[float]]) -> list[list[float]]:
        widths = {len(row) for row in grid}
        if len(widths) != 1 or widths.pop() < 2:
            raise ValueError("must be a rectangle of at least 2 x 2 elevations")
        return grid


class SyntheticSpec(_Model):
    """Gaussian peaks on a flat base (like the paper's experiments), drawn from `seed`."""

    rows: int = Field(default=200, ge=2, le=4000)
    cols: int = Field(default=200, ge=2, le=4000)
    cell_size_m: float = Field(default=25.0, gt=0)
    base_m: float = 0.0
    peaks: int = Field(default=8, ge=0, le=200)
    peak_height_m: tuple[float, float] = (100.0, 400.0)
    peak_sigma_m: tuple[float, float] = (200.0, 600.0)
    seed: int = Field(default=0, ge=0)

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

    id: str = Field(min_length=1)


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

    x_m: float
    y_m: float
    agl_m: float


class Threat(_Model):
    """A vertical cylinder: centre, radius and top altitude AMSL (None: unbounded)."""

    x_m: float
    y_m: float
    radius_m: float = Field(gt=0)
    top_m: float | None = None


class Uav(_Model):
    diameter_m: float = Field(ge=0)
    danger_margin_m: float = Field(ge=0)
    min_agl_m: float = Field(ge=0)
    max_agl_m: float = Field(gt=0)

    @field_validator("max_agl_m")
    @classmethod
    def _band(cls, value: float, info: ValidationInfo) -> float:
        low = info.data.get("min_agl_m")
        if low is not None and low >= value:
            raise ValueError("must be above min_agl_m")
        return value


class Weights(_Model):
    """Weights w1..w4 of eq. 7: length (m), threat (m), altitude std (m), smoothness (rad)."""

    length: float = Field(default=1.0, ge=0)
    threat: float = Field(default=1.0, ge=0)
    altitude: float = Field(default=1.0, ge=0)
    smoothness: float = Field(default=1.0, ge=0)


class Scenario(_Model):
    version: Literal[1]
    name: str = Field(min_length=1)
    origin: Origin
    terrain: TerrainSpec
    start: Endpoint
    goal: Endpoint
    threats: list[Threat] = []
    uav: Uav
    weights: Weights = Weights()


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
    return ScenarioError(_field_path(first["loc"]), message)


def parse_scenario(data: Any) -> Scenario:
    """Validate a decoded JSON object as a Scenario; raise ScenarioError naming the field."""
    if not isinstance(data, dict):
        raise ScenarioError("scenario", "must be a JSON object")
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        raise scenario_error_from_validation(exc) from None
