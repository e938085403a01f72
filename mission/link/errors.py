"""Errors of the mission protocol client: each carries its cause and prints it in one line."""

from __future__ import annotations

from mission.link.messages import MissionResult, result_name


class MissionLinkError(Exception):
    """Base class: any mission operation that did not end as asked."""


class ConnectionFailedError(MissionLinkError):
    """The link could not be opened, or no heartbeat came from the target in time."""


class MissionTimeoutError(MissionLinkError):
    """No (usable) answer within the retry budget. `seq` is the item waited for, if any."""

    def __init__(self, phase: str, seq: int | None = None, waited_s: float = 0.0) -> None:
        self.phase = phase
        self.seq = seq
        self.waited_s = waited_s
        where = f" at seq {seq}" if seq is not None else ""
        super().__init__(
            f"timeout in {phase}{where}: no answer from the vehicle after {waited_s:.1f} s"
        )


class MissionWrongSenderError(MissionTimeoutError):
    """Answers came, but only from systems/components other than the target."""

    def __init__(
        self,
        phase: str,
        expected: tuple[int, int],
        seen: set[tuple[int, int]],
        seq: int | None = None,
        waited_s: float = 0.0,
    ) -> None:
        super().__init__(phase, seq, waited_s)
        self.expected = expected
        self.seen = seen
        others = ", ".join(f"{s}/{c}" for s, c in sorted(seen))
        self.args = (
            f"wrong sender in {phase}: expected system/component {expected[0]}/{expected[1]}, "
            f"only heard {others}",
        )


class MissionAckError(MissionLinkError):
    """The vehicle answered with a `MISSION_ACK` other than ACCEPTED."""

    operation = "mission operation"

    def __init__(self, ack_code: int, seq: int | None = None, detail: str = "") -> None:
        self.ack_code = ack_code
        self.seq = seq
        try:
            self.result: MissionResult | None = MissionResult(ack_code)
        except ValueError:
            self.result = None
        where = f" at seq {seq}" if seq is not None else ""
        extra = f" ({detail})" if detail else ""
        super().__init__(
            f"{self.operation} rejected{where}: MISSION_ACK {result_name(ack_code)}{extra}"
        )


class MissionUploadError(MissionAckError):
    operation = "upload"


class MissionDeniedError(MissionUploadError):
    """`MAV_MISSION_DENIED`: another GCS is uploading, or the vehicle refuses this sender."""


class MissionNoSpaceError(MissionUploadError):
    """`MAV_MISSION_NO_SPACE`: more items than the vehicle can store."""


class MissionDownloadError(MissionAckError):
    operation = "download"


class MissionClearError(MissionAckError):
    operation = "clear"


class MissionVerifyError(MissionLinkError):
    """The read-back after an upload differs from what was sent."""

    def __init__(self, mismatches: list[str]) -> None:
        self.mismatches = mismatches
        first = mismatches[0] if mismatches else "no detail"
        more = f" (+{len(mismatches) - 1} more)" if len(mismatches) > 1 else ""
        super().__init__(f"read-back differs from the upload: {first}{more}")


def upload_error(ack_code: int, seq: int | None, detail: str = "") -> MissionUploadError:
    """The most specific upload error type for an ACK code."""
    if ack_code == MissionResult.DENIED:
        return MissionDeniedError(ack_code, seq, detail)
    if ack_code == MissionResult.NO_SPACE:
        return MissionNoSpaceError(ack_code, seq, detail)
    return MissionUploadError(ack_code, seq, detail)
