"""Malformed input raises only the format's own error (which the CLI turns into exit 2)."""

from __future__ import annotations

import json
from typing import Any

from hypothesis import given, settings
from hypothesis import strategies as st

from mission.formats.errors import PlanFormatError, WaypointsFormatError
from mission.formats.qgc_plan import read_plan, write_plan
from mission.formats.waypoints import read_waypoints, write_waypoints
from mission.items import Frame, MissionItem, renumber
from tests.mission.support import assert_same_items

_ITEMS = renumber(
    [
        MissionItem.home(-35.0, 149.0, 580.0),
        MissionItem.takeoff(-35.0, 149.0, 20.0, Frame.GLOBAL_RELATIVE_ALT_INT),
        MissionItem.waypoint(-35.001, 149.002, 60.0, Frame.GLOBAL_RELATIVE_ALT_INT, 4.0),
        MissionItem.return_to_launch(Frame.GLOBAL_RELATIVE_ALT_INT),
    ]
)
_WAYPOINTS = write_waypoints(_ITEMS)
_PLAN: dict[str, Any] = json.loads(write_plan(_ITEMS))

tokens = st.one_of(
    st.text(max_size=12),
    st.sampled_from(["nan", "inf", "-1", "1e39", "65536", "0x10", "1.5", "", "\t", "#", "\r\n"]),
    st.integers(-(2**40), 2**40).map(str),
    st.floats().map(repr),
)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 200), tokens), min_size=1, max_size=4))
def test_waypoints_reader_only_raises_its_error(edits: list[tuple[int, str]]) -> None:
    fields = _WAYPOINTS.replace("\n", "\t\n\t").split("\t")
    for index, token in edits:
        fields[index % len(fields)] = token
    text = "\t".join(fields)
    try:
        items = read_waypoints(text)
    except WaypointsFormatError as exc:
        assert exc.line >= 1 and str(exc).startswith(f"line {exc.line}: ")
    else:  # whatever was accepted writes and reads back the same
        assert_same_items(read_waypoints(write_waypoints(items)), items)


json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
    lambda children: (
        st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=8), children, max_size=4)
    ),
    max_leaves=12,
)
paths = st.sampled_from(
    [
        ("mission",),
        ("mission", "items"),
        ("mission", "items", 0),
        ("mission", "items", 1, "params"),
        ("mission", "items", 1, "params", 4),
        ("mission", "items", 2, "frame"),
        ("mission", "plannedHomePosition"),
        ("mission", "plannedHomePosition", 0),
        ("mission", "firmwareType"),
        ("geoFence",),
        ("version",),
    ]
)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(paths, json_values), min_size=1, max_size=3))
def test_plan_reader_only_raises_its_error(edits: list[tuple[tuple[Any, ...], Any]]) -> None:
    document = json.loads(json.dumps(_PLAN))
    for path, value in edits:
        target = document
        for key in path[:-1]:
            if not _has(target, key):
                break
            target = target[key]
        else:
            if _has(target, path[-1]) or isinstance(target, dict):
                target[path[-1]] = value
    try:
        plan = read_plan(json.dumps(document))
    except PlanFormatError as exc:
        assert exc.where
    else:
        assert plan.items[0].seq == 0


def _has(container: Any, key: Any) -> bool:
    if isinstance(container, dict):
        return isinstance(key, str) and key in container
    return isinstance(container, list) and isinstance(key, int) and key < len(container)
