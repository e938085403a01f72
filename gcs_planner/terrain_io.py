"""Reading terrain: DEM files (GeoTIFF, SRTM .hgt, ESRI .asc, .npy), the builtin DEM, synthetic
and inline grids, and scenario files. Every failure is a `ScenarioError` naming the field.

The product never reads `../shared`: the builtin terrain comes from matplotlib's sample data.
Given `max_cells`, a file's grid shape is read from its header and a larger grid is refused with
`GridTooLargeError` before anything is decoded (a small compressed file can hold a huge grid).
"""

from __future__ import annotations

import contextlib
import io
import json
import logging
import math
import re
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gcs_planner.planning.errors import ScenarioError
from gcs_planner.planning.problem import ScenarioLimits, check_limits
from gcs_planner.planning.scenario import (
    MAX_ALTITUDE_M,
    MAX_CELL_SIZE_M,
    MIN_ALTITUDE_M,
    MIN_CELL_SIZE_M,
    BuiltinTerrain,
    CellSize,
    FileTerrain,
    GridTerrain,
    Scenario,
    StoredTerrain,
    SyntheticTerrain,
    TerrainSpec,
    parse_scenario,
)
from gcs_planner.planning.synthetic import synthetic_terrain
from gcs_planner.planning.terrain import Terrain

StoredLookup = Callable[[str], Terrain]
FIELD = "terrain.file"
SUFFIXES = (".tif", ".tiff", ".hgt", ".asc", ".npy")
_GEOGRAPHIC_MODEL = 2  # GTModelTypeGeoKey: latitude/longitude grid in degrees


class GridTooLargeError(ScenarioError):
    """A terrain file whose grid (from its header) has more cells than allowed."""

    def __init__(self, cells: int, max_cells: int) -> None:
        super().__init__(FIELD, f"the grid has {cells} cells, over the limit of {max_cells}")
        self.cells = cells
        self.max_cells = max_cells

    def __reduce__(self) -> tuple[type[GridTooLargeError], tuple[int, int]]:  # type: ignore[override]
        return (GridTooLargeError, (self.cells, self.max_cells))


def _check_cells(shape: tuple[int, ...], max_cells: int | None) -> None:
    cells = math.prod(int(size) for size in shape)
    if max_cells is not None and cells > max_cells:
        raise GridTooLargeError(cells, max_cells)


def metres_per_degree(lat_deg: float) -> tuple[float, float]:
    """(east, north) metres per degree of longitude and latitude on WGS84 at `lat_deg`."""
    phi = math.radians(lat_deg)
    north = 111132.954 - 559.822 * math.cos(2 * phi) + 1.175 * math.cos(4 * phi)
    east = 111412.84 * math.cos(phi) - 93.5 * math.cos(3 * phi) + 0.118 * math.cos(5 * phi)
    return east, north


def _cells(cell_size_m: CellSize | None, field: str) -> tuple[float, float] | None:
    if cell_size_m is None:
        return None
    if isinstance(cell_size_m, int | float):
        sizes = (float(cell_size_m), float(cell_size_m))
    else:
        sizes = (float(cell_size_m[0]), float(cell_size_m[1]))
    if not all(math.isfinite(s) and s > 0 for s in sizes):
        raise ScenarioError(field, f"cell sizes must be positive, got {cell_size_m}")
    return sizes


def _check_cell_sizes(cells: tuple[float, float], field: str) -> None:
    for size in cells:
        if not (math.isfinite(size) and MIN_CELL_SIZE_M <= size <= MAX_CELL_SIZE_M):
            reason = f"cell size {size} m is outside [{MIN_CELL_SIZE_M}, {MAX_CELL_SIZE_M}] m"
            raise ScenarioError(field, reason)


def _check_elevations(grid: NDArray[np.float64], field: str) -> None:
    """Finite elevations must be physical; no-data and NaN cells are reported by the limits."""
    outside = np.isfinite(grid) & ((grid < MIN_ALTITUDE_M) | (grid > MAX_ALTITUDE_M))
    if outside.any():
        row, col = np.argwhere(outside)[0]
        raise ScenarioError(
            field,
            f"{int(outside.sum())} cells are outside [{MIN_ALTITUDE_M}, {MAX_ALTITUDE_M}] m AMSL "
            f"(first at row {row}, col {col}: {grid[row, col]} m)",
        )


def _make(grid: NDArray[np.float64], cells: tuple[float, float] | None, field: str) -> Terrain:
    if cells is None:
        raise ScenarioError(field, "this format carries no cell size: give cell_size_m")
    if grid.ndim != 2 or min(grid.shape) < 2:
        raise ScenarioError(field, f"needs a 2-D grid of at least 2 x 2, got shape {grid.shape}")
    _check_cell_sizes(cells, field)
    _check_elevations(grid, field)
    return Terrain(grid, cells[0], cells[1])


class _NotTagParsing(logging.Filter):
    """Drops tifffile's notes about tags it cannot parse (GDAL_NODATA that does not fit the
    sample type: the value is read from the raw tag instead)."""

    def filter(self, record: logging.LogRecord) -> bool:
        return "tag raised" not in record.getMessage()


@contextlib.contextmanager
def _quiet_tifffile() -> Iterator[None]:
    tiff_logger = logging.getLogger("tifffile")
    note_filter = _NotTagParsing()
    tiff_logger.addFilter(note_filter)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            yield
    finally:
        tiff_logger.removeFilter(note_filter)


def _read_tiff(data: bytes, override: tuple[float, float] | None, max_cells: int | None) -> Terrain:
    import tifffile

    with _quiet_tifffile(), tifffile.TiffFile(io.BytesIO(data)) as tif:
        page = tif.pages[0]
        _check_cells(tuple(page.shape), max_cells)
        _check_cells(tuple(page.chunks), max_cells)  # one tile: its decode buffer
        grid = np.asarray(page.asarray(), dtype=np.float64)
        tags = {tag.name: tag.value for tag in page.tags.values()}  # type: ignore[union-attr]
    grid = np.squeeze(grid)
    nodata = tags.get("GDAL_NODATA")
    if nodata is not None:
        try:
            value = float(str(nodata).strip().strip("\x00"))
        except ValueError:
            value = math.nan
        if math.isfinite(value):
            grid = np.where(np.isclose(grid, value, rtol=1e-6), np.nan, grid)
    cells = override
    scale = tags.get("ModelPixelScaleTag")
    if cells is None and scale is not None:
        sx, sy = float(scale[0]), float(scale[1])
        geo = tags.get("GeoKeyDirectoryTag")
        tie = tags.get("ModelTiepointTag")
        if geo is not None and _model_type(geo) == _GEOGRAPHIC_MODEL and tie is not None:
            lat_deg = float(tie[4]) - sy * grid.shape[0] / 2
            east, north = metres_per_degree(lat_deg)
            cells = (sx * east, sy * north)
        else:
            cells = (sx, sy)
    return _make(grid, cells, FIELD)


def _model_type(geokeys: tuple[int, ...]) -> int | None:
    keys = list(geokeys)
    for i in range(4, len(keys) - 3, 4):
        if keys[i] == 1024 and keys[i + 1] == 0:
            return int(keys[i + 3])
    return None


def _read_hgt(
    data: bytes, filename: str, override: tuple[float, float] | None, max_cells: int | None
) -> Terrain:
    samples = len(data) // 2
    side = math.isqrt(samples)
    if side * side != samples or side < 2 or len(data) % 2:
        raise ScenarioError(FIELD, f"{filename}: an SRTM .hgt file holds a square of int16")
    _check_cells((side, side), max_cells)
    grid = np.frombuffer(data, dtype=">i2").reshape(side, side).astype(np.float64)
    grid[grid == -32768] = np.nan
    cells = override
    if cells is None:
        match = re.match(r"([NS])(\d{1,2})[EW]\d{1,3}", Path(filename).name.upper())
        if match is None:
            reason = f"{filename}: name is not like N36W084.hgt, give cell_size_m"
            raise ScenarioError(FIELD, reason)
        lat_deg = int(match.group(2)) * (1 if match.group(1) == "N" else -1) + 0.5
        east, north = metres_per_degree(lat_deg)
        step_deg = 1.0 / (side - 1)
        cells = (step_deg * east, step_deg * north)
    return _make(grid, cells, FIELD)


def _read_asc(data: bytes, override: tuple[float, float] | None, max_cells: int | None) -> Terrain:
    try:
        lines = data.decode("ascii").splitlines()
    except UnicodeDecodeError:
        raise ScenarioError(FIELD, "an ESRI ASCII grid must be ASCII text") from None
    header: dict[str, str] = {}
    body_start = 0
    for line in lines:
        parts = line.split()
        if len(parts) != 2 or not parts[0][:1].isalpha():
            break
        header[parts[0].lower()] = parts[1]
        body_start += 1
    try:
        ncols, nrows = int(header["ncols"]), int(header["nrows"])
        if min(ncols, nrows) < 2:
            raise ScenarioError(FIELD, f"ESRI ASCII grid of {nrows} x {ncols}: needs 2 x 2")
        _check_cells((ncols, nrows), max_cells)
        if "cellsize" in header:
            dx = dy = float(header["cellsize"])
        else:
            dx, dy = float(header["dx"]), float(header["dy"])
        values = np.array(" ".join(lines[body_start:]).split(), dtype=np.float64)
    except KeyError as exc:
        raise ScenarioError(FIELD, f"ESRI ASCII grid header lacks {exc.args[0]}") from None
    except ScenarioError:
        raise
    except ValueError as exc:
        raise ScenarioError(FIELD, f"ESRI ASCII grid is not numeric: {exc}") from None
    if values.size != ncols * nrows:
        raise ScenarioError(FIELD, f"ESRI ASCII grid has {values.size} values, not {nrows}x{ncols}")
    grid = values.reshape(nrows, ncols)
    if "nodata_value" in header:
        grid[grid == float(header["nodata_value"])] = np.nan
    return _make(grid, override or (dx, dy), FIELD)


def _npy_shape(data: bytes) -> tuple[int, ...]:
    stream = io.BytesIO(data)
    version = np.lib.format.read_magic(stream)
    if version == (1, 0):
        shape, _, _ = np.lib.format.read_array_header_1_0(stream)
    else:
        shape, _, _ = np.lib.format.read_array_header_2_0(stream)
    return tuple(int(size) for size in shape)


def _read_npy(data: bytes, override: tuple[float, float] | None, max_cells: int | None) -> Terrain:
    try:
        shape = _npy_shape(data)
    except (ValueError, OSError, TypeError):
        raise ScenarioError(FIELD, "not a .npy file (no valid header)") from None
    _check_cells(shape, max_cells)
    try:
        array = np.load(io.BytesIO(data), allow_pickle=False)
        grid = np.asarray(array, dtype=np.float64)
    except (ValueError, OSError, TypeError):
        raise ScenarioError(FIELD, "not a numeric .npy array") from None
    return _make(grid, override, FIELD)


def read_terrain_bytes(
    data: bytes, filename: str, cell_size_m: CellSize | None, max_cells: int | None = None
) -> Terrain:
    """Decode a DEM file's bytes; the format comes from the file name's suffix.

    With `max_cells`, a grid larger than that is refused from the header, before decoding."""
    override = _cells(cell_size_m, "terrain.cell_size_m")
    suffix = Path(filename).suffix.lower()
    try:
        if suffix in (".tif", ".tiff"):
            return _read_tiff(data, override, max_cells)
        if suffix == ".hgt":
            return _read_hgt(data, filename, override, max_cells)
        if suffix == ".asc":
            return _read_asc(data, override, max_cells)
        if suffix == ".npy":
            return _read_npy(data, override, max_cells)
    except (ScenarioError, MemoryError):
        raise
    except Exception:  # noqa: BLE001 - any decoder failure is bad input; its text is internal
        reason = f"cannot decode {filename}: damaged, or not a {suffix} file this reader supports"
        raise ScenarioError(FIELD, reason) from None
    raise ScenarioError(FIELD, f"unknown terrain format {suffix!r}; use one of {SUFFIXES}")


def jacksboro_terrain() -> Terrain:
    """matplotlib's bundled USGS DEM (3 arc-second cells converted to metres)."""
    from matplotlib import cbook

    dem: Any = cbook.get_sample_data("jacksboro_fault_dem.npz")
    grid = np.asarray(dem["elevation"], dtype=np.float64)
    lat_deg = (float(dem["ymin"]) + float(dem["ymax"])) / 2
    east, north = metres_per_degree(lat_deg)
    return Terrain(grid, float(dem["dx"]) * east, float(dem["dy"]) * north)


def load_terrain(
    spec: TerrainSpec, base_dir: Path | None, stored: StoredLookup | None = None
) -> Terrain:
    """The terrain a scenario names; relative files resolve against `base_dir`."""
    if isinstance(spec, FileTerrain):
        path = Path(spec.file)
        if not path.is_absolute() and base_dir is not None:
            path = base_dir / path
        try:
            data = path.read_bytes()
        except OSError as exc:
            raise ScenarioError(FIELD, f"cannot read {path}: {exc.strerror or exc}") from None
        return read_terrain_bytes(data, path.name, spec.cell_size_m)
    if isinstance(spec, GridTerrain):
        grid = np.asarray(spec.grid_m, dtype=np.float64)
        return _make(grid, _cells(spec.cell_size_m, "terrain.cell_size_m"), "terrain.grid_m")
    if isinstance(spec, SyntheticTerrain):
        return synthetic_terrain(spec.synthetic)
    if isinstance(spec, BuiltinTerrain):
        return jacksboro_terrain()
    if isinstance(spec, StoredTerrain):
        if stored is None:
            raise ScenarioError("terrain.id", "stored terrains are only available in the service")
        try:
            return stored(spec.id)
        except KeyError:
            raise ScenarioError("terrain.id", f"no stored terrain {spec.id!r}") from None
    raise ScenarioError("terrain", f"unsupported terrain {type(spec).__name__}")


def load_scenario_file(
    path: Path, limits: ScenarioLimits | None = None
) -> tuple[Scenario, Terrain]:
    """Read, validate and load a scenario JSON file and its terrain."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError("scenario", f"cannot read {path}: {exc}") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ScenarioError("scenario", f"not valid JSON: {exc}") from None
    scenario = parse_scenario(data)
    terrain = load_terrain(scenario.terrain, path.parent)
    check_limits(scenario, terrain, limits or ScenarioLimits())
    return scenario, terrain
