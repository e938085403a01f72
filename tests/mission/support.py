"""Shared test helpers for mission tests: item comparison, hypothesis strategies, testdata."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import pytest
from hypothesis import strategies as st

from mission.items import INT32_MAX, INT32_MIN, MissionItem, has_position, renumber
from mission.mavlink_names import COMMAND_NAMES, FRAME_NAMES

TESTDATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "testdata"
MISSIONS = TESTDATA / "ardupilot-missions"


def mission_files() -> list[Path]:
    """The real ArduPilot missions (skips the test when ../shared is not there)."""
    if not MISSIONS.is_dir():
        pytest.skip(f"{MISSIONS} is not available")
    return sorted(MISSIONS.glob("*.txt"))


def same_float(a: float, b: float, tol: float = 0.0) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return abs(a - b) <= tol


def assert_same_items(
    got: Sequence[MissionItem], want: Sequence[MissionItem], *, check_current: bool = True
) -> None:
    """Command, frame, params, lat/lon (1e-7 deg), alt (1 mm), autocontinue: item for item."""
    assert len(got) == len(want)
    for index, (a, b) in enumerate(zip(got, want, strict=True)):
        where = f"item {index}: {a} != {b}"
        assert (a.seq, a.command, a.frame, a.autocontinue) == (
            b.seq,
            b.command,
            b.frame,
            b.autocontinue,
        ), where
        assert (a.x, a.y) == (b.x, b.y), where
        assert same_float(a.z, b.z, 1e-3), where
        for name in ("param1", "param2", "param3", "param4"):
            assert same_float(getattr(a, name), getattr(b, name)), f"{where} ({name})"
        if check_current:
            assert a.current == b.current, where


# Params and altitudes are float32 on the wire, and items hold them as float32.
finite_floats = st.floats(allow_nan=False, allow_infinity=False, width=32)
param_floats = st.floats(allow_nan=True, allow_infinity=False, width=32)
int32s = st.integers(min_value=INT32_MIN, max_value=INT32_MAX)


known_frames = st.sampled_from(sorted(FRAME_NAMES))
known_commands = st.sampled_from(sorted(COMMAND_NAMES))
lat_e7s = st.integers(min_value=-900_000_000, max_value=900_000_000)
lon_e7s = st.integers(min_value=-1_800_000_000, max_value=1_800_000_000)


@st.composite
def mission_items(draw: st.DrawFn, with_current: bool = True) -> MissionItem:
    """Items a file may hold: MAVLink frames and commands, positions on the globe."""
    frame, command = draw(known_frames), draw(known_commands)
    positioned = has_position(frame, command)
    return MissionItem(
        seq=0,
        frame=frame,
        command=command,
        current=draw(st.integers(0, 1)) if with_current else 0,
        autocontinue=draw(st.integers(0, 1)),
        param1=draw(param_floats),
        param2=draw(param_floats),
        param3=draw(param_floats),
        param4=draw(param_floats),
        x=draw(lat_e7s if positioned else int32s),
        y=draw(lon_e7s if positioned else int32s),
        z=draw(finite_floats),
    )


def missions(with_current: bool = True) -> st.SearchStrategy[list[MissionItem]]:
    return st.lists(mission_items(with_current), min_size=1, max_size=12).map(renumber)
