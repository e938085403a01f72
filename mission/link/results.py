"""What the mission operations return when they succeed, and the retry policy they follow."""

from __future__ import annotations

from dataclasses import dataclass, field

from mission.items import MissionItem


@dataclass(frozen=True, slots=True)
class RetryPolicy:
    """Timeouts and retries (defaults from the MAVLink mission protocol spec).

    `MISSION_CLEAR_ALL` and `MISSION_SET_CURRENT` are re-sent after `timeout_s` without an
    answer, at most `retries` times. In an upload or download, whatever the vehicle waits for
    (`MISSION_COUNT`, `MISSION_REQUEST_LIST`, an item, an item request) is re-sent every
    `item_timeout_s`, and the transfer gives up after `retries * timeout_s` without progress:
    the same time budget, on the faster item timer.
    """

    timeout_s: float = 1.5
    item_timeout_s: float = 0.25
    retries: int = 5

    def __post_init__(self) -> None:
        if not self.timeout_s > 0:
            raise ValueError(f"timeout_s must be > 0, got {self.timeout_s}")
        if not self.item_timeout_s > 0:
            raise ValueError(f"item_timeout_s must be > 0, got {self.item_timeout_s}")
        if self.retries < 0:
            raise ValueError(f"retries must be >= 0, got {self.retries}")

    @property
    def stall_s(self) -> float:
        """How long an item transfer may go without progress before it fails."""
        return max(self.timeout_s * self.retries, self.timeout_s)


@dataclass(frozen=True, slots=True)
class DownloadResult:
    items: list[MissionItem]
    mission_type: int
    retries: int
    duration_s: float


@dataclass(frozen=True, slots=True)
class UploadResult:
    """An upload the vehicle ACCEPTED (and, with `verify`, read back identical)."""

    items_sent: int
    mission_type: int
    retries: int
    duration_s: float
    verified: bool
    skipped_seqs: tuple[int, ...] = ()  # seqs not compared (rewritten by the autopilot)
    read_back: list[MissionItem] = field(default_factory=list)
    sent: list[MissionItem] = field(default_factory=list)  # as numbered on the wire
    home_row_dropped: bool = False  # the file's home row was not sent (PX4 has no home item)


@dataclass(frozen=True, slots=True)
class ClearResult:
    mission_type: int
    retries: int
    duration_s: float


@dataclass(frozen=True, slots=True)
class SetCurrentResult:
    seq: int
    retries: int
    duration_s: float
