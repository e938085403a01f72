"""Terrain loaders: each file format (small files in tmp_path), the real GeoTIFF, builtin,
synthetic, inline and stored terrain, scenario files; every failure names the field."""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import numpy as np
import pytest
import tifffile
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from gcs_planner.planning.errors import ScenarioError
from gcs_planner.planning.problem import ScenarioLimits
from gcs_planner.planning.scenario import FileTerrain, StoredTerrain, parse_scenario
from gcs_planner.planning.terrain import Terrain
from gcs_planner.terrain_io import (
    GridTooLargeError,
    jacksboro_terrain,
    load_scenario_file,
    load_terrain,
    metres_per_degree,
    read_terrain_bytes,
)

SHARED = Path(__file__).resolve().parents[2] / ".." / "shared"
CHRISTMAS = SHARED / "testdata" / "terrain" / "ChrismasTerrain.tif"
GRID = np.array([[10.0, 20.0, 30.0], [40.0, 50.0, 60.0]])


def _write_geotiff(path: Path, grid: np.ndarray, scale: tuple[float, float] | None) -> None:
    extratags = []
    if scale is not None:
        extratags.append((33550, "d", 3, (scale[0], scale[1], 0.0), False))
    tifffile.imwrite(path, grid.astype(np.float32), extratags=extratags)


def test_geotiff_with_pixel_scale(tmp_path: Path) -> None:
    path = tmp_path / "dem.tif"
    _write_geotiff(path, GRID, (5.0, 7.5))
    terrain = load_terrain(FileTerrain(file="dem.tif"), tmp_path)
    np.testing.assert_array_equal(terrain.elevation_m, GRID)
    assert (terrain.cell_x_m, terrain.cell_y_m) == (5.0, 7.5)
    override = load_terrain(FileTerrain(file=str(path), cell_size_m=2.0), None)
    assert (override.cell_x_m, override.cell_y_m) == (2.0, 2.0)


def test_geotiff_without_scale_needs_a_cell_size(tmp_path: Path) -> None:
    _write_geotiff(tmp_path / "plain.tiff", GRID, None)
    with pytest.raises(ScenarioError, match="cell_size_m") as caught:
        load_terrain(FileTerrain(file="plain.tiff"), tmp_path)
    assert caught.value.field == "terrain.file"


def test_the_real_christmas_island_geotiff(caplog: pytest.LogCaptureFixture) -> None:
    if not CHRISTMAS.is_file():
        pytest.skip("shared test data not available")
    terrain = read_terrain_bytes(CHRISTMAS.read_bytes(), CHRISTMAS.name, None)
    assert "GDAL_NODATA" not in caplog.text  # tifffile's note about the tag is not shown
    assert (terrain.rows, terrain.cols) == (879, 1045)
    assert (terrain.cell_x_m, terrain.cell_y_m) == (5.0, 5.0)
    assert 48.0 < terrain.min_m < 50.0 and 295.0 < terrain.max_m < 297.0
    assert np.isfinite(terrain.elevation_m).all()


def test_srtm_hgt(tmp_path: Path) -> None:
    grid = (np.arange(9).reshape(3, 3) * 10).astype(">i2")
    grid[1, 1] = -32768  # SRTM void
    (tmp_path / "N36W084.hgt").write_bytes(grid.tobytes())
    terrain = load_terrain(FileTerrain(file="N36W084.hgt"), tmp_path)
    assert terrain.elevation_m[0, 2] == 20.0
    assert np.isnan(terrain.elevation_m[1, 1])
    east, north = metres_per_degree(36.5)
    assert terrain.cell_x_m == pytest.approx(0.5 * east)  # 3 samples: half a degree apart
    assert terrain.cell_y_m == pytest.approx(0.5 * north)


def test_srtm_hgt_errors(tmp_path: Path) -> None:
    (tmp_path / "bad.hgt").write_bytes(b"\x00" * 10)
    with pytest.raises(ScenarioError, match="square"):
        load_terrain(FileTerrain(file="bad.hgt"), tmp_path)
    (tmp_path / "dem.hgt").write_bytes(np.zeros((2, 2), ">i2").tobytes())
    with pytest.raises(ScenarioError, match="cell_size_m"):
        load_terrain(FileTerrain(file="dem.hgt"), tmp_path)
    terrain = load_terrain(FileTerrain(file="dem.hgt", cell_size_m=30.0), tmp_path)
    assert terrain.cell_x_m == 30.0


def test_esri_ascii_grid(tmp_path: Path) -> None:
    text = (
        "ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 25\nNODATA_value -9999\n"
        "10 20 30\n40 -9999 60\n"
    )
    (tmp_path / "dem.asc").write_text(text)
    terrain = load_terrain(FileTerrain(file="dem.asc"), tmp_path)
    assert terrain.cell_x_m == 25.0 and terrain.elevation_m[0, 1] == 20.0
    assert np.isnan(terrain.elevation_m[1, 1])


def test_esri_ascii_errors(tmp_path: Path) -> None:
    (tmp_path / "short.asc").write_text("ncols 3\nnrows 2\ncellsize 1\n1 2 3\n")
    with pytest.raises(ScenarioError, match="values"):
        load_terrain(FileTerrain(file="short.asc"), tmp_path)
    (tmp_path / "nohead.asc").write_text("ncols 2\n1 2\n3 4\n")
    with pytest.raises(ScenarioError, match="nrows"):
        load_terrain(FileTerrain(file="nohead.asc"), tmp_path)


def test_npy(tmp_path: Path) -> None:
    np.save(tmp_path / "dem.npy", GRID)
    terrain = load_terrain(FileTerrain(file="dem.npy", cell_size_m=[3.0, 4.0]), tmp_path)
    assert (terrain.cell_x_m, terrain.cell_y_m) == (3.0, 4.0)
    with pytest.raises(ScenarioError, match="cell_size_m"):
        load_terrain(FileTerrain(file="dem.npy"), tmp_path)


@settings(max_examples=25, deadline=None)
@given(
    grid=arrays(
        np.float64,
        st.tuples(st.integers(2, 6), st.integers(2, 6)),
        elements=st.floats(-400.0, 9000.0, allow_nan=False, width=32),
    )
)
def test_formats_round_trip(grid: np.ndarray) -> None:
    import io

    buffer = io.BytesIO()
    np.save(buffer, grid)
    assert np.array_equal(read_terrain_bytes(buffer.getvalue(), "a.npy", 1.0).elevation_m, grid)
    buffer = io.BytesIO()
    tifffile.imwrite(buffer, grid.astype(np.float32))
    tif = read_terrain_bytes(buffer.getvalue(), "a.tif", 1.0)
    assert np.array_equal(tif.elevation_m, grid.astype(np.float32))
    rows = "\n".join(" ".join(repr(float(v)) for v in row) for row in grid)
    text = f"ncols {grid.shape[1]}\nnrows {grid.shape[0]}\ncellsize 2\n{rows}\n"
    assert np.array_equal(read_terrain_bytes(text.encode(), "a.asc", None).elevation_m, grid)


def test_unknown_and_undecodable_files(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="unknown terrain format"):
        read_terrain_bytes(b"x", "dem.png", 1.0)
    with pytest.raises(ScenarioError, match="cannot decode") as caught:
        read_terrain_bytes(b"not a tiff", "dem.tif", 1.0)
    assert caught.value.field == "terrain.file"
    with pytest.raises(ScenarioError, match="cannot read"):
        load_terrain(FileTerrain(file="missing.tif"), tmp_path)
    with pytest.raises(ScenarioError, match="cell_size_m"):
        read_terrain_bytes(b"", "dem.npy", -1.0)


def test_builtin_jacksboro() -> None:
    terrain = jacksboro_terrain()
    assert (terrain.rows, terrain.cols) == (344, 403)
    assert terrain.cell_x_m == pytest.approx(74.5, abs=0.5)
    assert terrain.cell_y_m == pytest.approx(92.6, abs=0.5)
    assert terrain.min_m == 236.0 and terrain.max_m == 1076.0


def test_synthetic_is_seeded() -> None:
    spec = {"synthetic": {"rows": 30, "cols": 40, "cell_size_m": 10.0, "peaks": 3, "seed": 9}}
    scenario = parse_scenario(_scenario(spec))
    first = load_terrain(scenario.terrain, None)
    second = load_terrain(scenario.terrain, None)
    assert first.elevation_m.shape == (30, 40)
    assert np.array_equal(first.elevation_m, second.elevation_m)
    assert first.max_m > first.min_m >= 0.0
    other = parse_scenario(_scenario({"synthetic": {"rows": 30, "cols": 40, "seed": 10}}))
    assert not np.array_equal(load_terrain(other.terrain, None).elevation_m, first.elevation_m)


def test_stored_terrain_through_the_lookup() -> None:
    stored = Terrain(GRID, 1.0, 1.0)
    lookup = {"t1": stored}
    assert load_terrain(StoredTerrain(id="t1"), None, lookup.__getitem__) is stored
    with pytest.raises(ScenarioError, match="no stored terrain") as caught:
        load_terrain(StoredTerrain(id="t2"), None, lookup.__getitem__)
    assert caught.value.field == "terrain.id"
    with pytest.raises(ScenarioError, match="service"):
        load_terrain(StoredTerrain(id="t1"), None)


def _scenario(terrain: dict[str, object]) -> dict[str, object]:
    return {
        "version": 1,
        "name": "io",
        "origin": {"lat_deg": 0.0, "lon_deg": 0.0},
        "terrain": terrain,
        "start": {"x_m": 1.0, "y_m": 1.0, "agl_m": 50.0},
        "goal": {"x_m": 9.0, "y_m": 4.0, "agl_m": 50.0},
        "threats": [],
        "uav": {"diameter_m": 1.0, "danger_margin_m": 1.0, "min_agl_m": 20.0, "max_agl_m": 90.0},
    }


def test_scenario_file_with_a_relative_dem(tmp_path: Path) -> None:
    folder = tmp_path / "mission"
    folder.mkdir()
    np.save(folder / "dem.npy", np.zeros((6, 11)))
    path = folder / "scenario.json"
    path.write_text(json.dumps(_scenario({"file": "dem.npy", "cell_size_m": 1.0})))
    scenario, terrain = load_scenario_file(path)
    assert scenario.name == "io" and terrain.cols == 11
    with pytest.raises(ScenarioError, match="exceeds") as caught:
        load_scenario_file(path, ScenarioLimits(max_cells=10))
    assert caught.value.field == "terrain"


def test_scenario_file_errors(tmp_path: Path) -> None:
    path = tmp_path / "bad.json"
    path.write_text("{ not json")
    with pytest.raises(ScenarioError, match="not valid JSON") as caught:
        load_scenario_file(path)
    assert caught.value.field == "scenario"
    path.write_text("[1, 2]")
    with pytest.raises(ScenarioError, match="JSON object"):
        load_scenario_file(path)
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario_file(tmp_path / "absent.json")


def test_geographic_geotiff_cells_become_metres(tmp_path: Path) -> None:
    step_deg = 1.0 / 1200.0  # 3 arc-seconds
    geokeys = (1, 1, 0, 1, 1024, 0, 1, 2)  # GTModelTypeGeoKey = 2: geographic
    tifffile.imwrite(
        tmp_path / "geo.tif",
        np.zeros((4, 5), np.float32),
        extratags=[
            (33550, "d", 3, (step_deg, step_deg, 0.0), False),
            (33922, "d", 6, (0.0, 0.0, 0.0, -84.4, 36.7, 0.0), False),
            (34735, "H", len(geokeys), geokeys, False),
        ],
    )
    terrain = load_terrain(FileTerrain(file="geo.tif"), tmp_path)
    east, north = metres_per_degree(36.7 - 2 * step_deg)
    assert terrain.cell_x_m == pytest.approx(step_deg * east)
    assert terrain.cell_y_m == pytest.approx(step_deg * north)
    assert 70.0 < terrain.cell_x_m < 80.0 and 90.0 < terrain.cell_y_m < 95.0


def _tiled_tiff(side: int, tile: int = 256) -> bytes:
    """A zlib-tiled float32 GeoTIFF of side x side zeros: a few kB per million cells."""
    import io

    zeros = np.zeros((tile, tile), dtype=np.float32)
    tiles = (zeros for _ in range((-(-side // tile)) ** 2))
    buffer = io.BytesIO()
    tifffile.imwrite(
        buffer,
        tiles,
        shape=(side, side),
        dtype=np.float32,
        tile=(tile, tile),
        compression="zlib",
        extratags=[(33550, "d", 3, (5.0, 5.0, 0.0), False)],
    )
    return buffer.getvalue()


def _npy_header(shape: tuple[int, int]) -> bytes:
    """Only the header of a float64 .npy file: decoding it would fail, reading the shape not."""
    import io

    buffer = io.BytesIO()
    header = {"descr": "<f8", "fortran_order": False, "shape": shape}
    np.lib.format.write_array_header_1_0(buffer, header)
    return buffer.getvalue()


@pytest.mark.parametrize(
    ("filename", "data", "cells"),
    [
        ("bomb.tif", _tiled_tiff(2000), 4_000_000),
        ("bomb.npy", _npy_header((3000, 4000)), 12_000_000),
        ("N36W084.hgt", bytes(2 * 1201 * 1201), 1201 * 1201),
        ("bomb.asc", b"ncols 5000\nnrows 4000\ncellsize 5\n1 2 3\n", 20_000_000),
    ],
)
def test_a_grid_over_the_cell_limit_is_refused_from_its_header(
    filename: str, data: bytes, cells: int
) -> None:
    """The shape comes from the header; nothing is decoded (the .npy and .asc have no data)."""
    with pytest.raises(GridTooLargeError) as caught:
        read_terrain_bytes(data, filename, 5.0, max_cells=1_000_000)
    assert (caught.value.cells, caught.value.max_cells) == (cells, 1_000_000)
    assert caught.value.field == "terrain.file" and "over the limit of 1000000" in str(caught.value)
    again = pickle.loads(pickle.dumps(caught.value))  # it crosses a process boundary
    assert isinstance(again, GridTooLargeError) and again.cells == cells


@settings(max_examples=25, deadline=None)
@given(
    shape=st.tuples(st.integers(2, 12), st.integers(2, 12)),
    max_cells=st.integers(4, 144),
    suffix=st.sampled_from([".npy", ".tif", ".asc"]),
)
def test_the_cell_limit_refuses_exactly_the_grids_over_it(
    shape: tuple[int, int], max_cells: int, suffix: str
) -> None:
    import io

    grid = np.arange(shape[0] * shape[1], dtype=np.float64).reshape(shape)
    buffer = io.BytesIO()
    if suffix == ".npy":
        np.save(buffer, grid)
    elif suffix == ".tif":
        tifffile.imwrite(buffer, grid.astype(np.float32))
    else:
        rows = "\n".join(" ".join(str(v) for v in row) for row in grid)
        buffer.write(f"ncols {shape[1]}\nnrows {shape[0]}\ncellsize 2\n{rows}\n".encode())
    data = buffer.getvalue()
    if shape[0] * shape[1] > max_cells:
        with pytest.raises(GridTooLargeError):
            read_terrain_bytes(data, f"dem{suffix}", 2.0, max_cells=max_cells)
    else:
        terrain = read_terrain_bytes(data, f"dem{suffix}", 2.0, max_cells=max_cells)
        assert np.array_equal(terrain.elevation_m, grid)


def test_file_cell_sizes_and_elevations_must_be_physical(tmp_path: Path) -> None:
    _write_geotiff(tmp_path / "tiny.tif", GRID, (1e-300, 1e-300))
    with pytest.raises(ScenarioError, match=r"cell size 1e-300 m is outside \[0.01, 100000.0\]"):
        load_terrain(FileTerrain(file="tiny.tif"), tmp_path)
    grid = GRID.copy()
    grid[1, 2] = 1e30
    np.save(tmp_path / "high.npy", grid)
    with pytest.raises(ScenarioError, match="1 cells are outside") as caught:
        load_terrain(FileTerrain(file="high.npy", cell_size_m=5.0), tmp_path)
    assert "row 1, col 2" in caught.value.reason


def test_a_decoder_failure_shows_no_internal_text() -> None:
    for filename, data in (("dem.tif", b"II*\x00garbage"), ("dem.npy", b"\x93NUMPY\x01\x00zz")):
        with pytest.raises(ScenarioError) as caught:
            read_terrain_bytes(data, filename, 1.0)
        reason = caught.value.reason
        assert "Error" not in reason and "Traceback" not in reason and "b'" not in reason
        assert filename.split(".")[1] in reason
