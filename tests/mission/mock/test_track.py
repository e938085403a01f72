"""The flown track CSV: its columns, and rows a reader sees while it is written."""

from __future__ import annotations

from pathlib import Path

from mission.mock.track import TRACK_COLUMNS, TrackSample, TrackWriter, read_track


def test_rows_are_readable_while_writing_and_keep_their_values(tmp_path: Path) -> None:
    path = tmp_path / "track.csv"
    writer = TrackWriter(path)
    first = TrackSample(0.5, -35.36326201, 149.16523701, 584.125, "AUTO", 1)
    writer.write(first)
    assert read_track(path) == [first]  # flushed: visible before close
    writer.write(TrackSample(1.5, -35.0, 149.0, 600.0, "RTL", 4))
    writer.close()
    writer.write(TrackSample(2.5, 0.0, 0.0, 0.0, "LAND", 5))  # after close: ignored
    lines = path.read_text().splitlines()
    assert lines[0].split(",") == list(TRACK_COLUMNS)
    assert lines[0] == "t_s,lat_deg,lon_deg,alt_amsl_m,mode,current_seq"
    assert [s.mode for s in read_track(path)] == ["AUTO", "RTL"]
