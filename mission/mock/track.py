"""The flown track as CSV: `t_s, lat_deg, lon_deg, alt_amsl_m, mode, current_seq`.

One row per sample (simulated seconds since the vehicle started); the file is flushed after
every row, so a reader sees whole rows while the vehicle flies.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

TRACK_COLUMNS = ("t_s", "lat_deg", "lon_deg", "alt_amsl_m", "mode", "current_seq")


@dataclass(frozen=True, slots=True)
class TrackSample:
    t_s: float
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    mode: str
    current_seq: int


class TrackWriter:
    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._file: TextIO = self.path.open("w", encoding="utf-8", newline="")
        self._csv = csv.writer(self._file)
        self._csv.writerow(TRACK_COLUMNS)
        self._file.flush()

    def write(self, sample: TrackSample) -> None:
        if self._file.closed:
            return
        self._csv.writerow(
            (
                f"{sample.t_s:.2f}",
                f"{sample.lat_deg:.8f}",
                f"{sample.lon_deg:.8f}",
                f"{sample.alt_amsl_m:.3f}",
                sample.mode,
                sample.current_seq,
            )
        )
        self._file.flush()

    def close(self) -> None:
        self._file.close()


def read_track(path: str | Path) -> list[TrackSample]:
    """The samples of a track file (for tests and tools)."""
    with Path(path).open(encoding="utf-8", newline="") as handle:
        rows = list(csv.DictReader(handle))
    return [
        TrackSample(
            t_s=float(row["t_s"]),
            lat_deg=float(row["lat_deg"]),
            lon_deg=float(row["lon_deg"]),
            alt_amsl_m=float(row["alt_amsl_m"]),
            mode=row["mode"],
            current_seq=int(row["current_seq"]),
        )
        for row in rows
    ]
