"""The MAVLink mission link: transport interface, protocol client, results and errors.

`connect(url)` opens a pymavlink link (the only place pymavlink is used) and returns a
`MissionClient`; tests can run the same client over `memory_pair()`.
"""

from mission.link.client import MissionClient, connect
from mission.link.errors import (
    ConnectionFailedError,
    MissionAckError,
    MissionClearError,
    MissionDeniedError,
    MissionDownloadError,
    MissionLinkError,
    MissionNoSpaceError,
    MissionTimeoutError,
    MissionUploadError,
    MissionVerifyError,
    MissionWrongSenderError,
)
from mission.link.messages import MissionResult
from mission.link.results import (
    ClearResult,
    DownloadResult,
    RetryPolicy,
    SetCurrentResult,
    UploadResult,
)
from mission.link.transport import MemoryTransport, Transport, TransportClosedError, memory_pair

__all__ = [
    "ClearResult",
    "ConnectionFailedError",
    "DownloadResult",
    "MemoryTransport",
    "MissionAckError",
    "MissionClearError",
    "MissionClient",
    "MissionDeniedError",
    "MissionDownloadError",
    "MissionLinkError",
    "MissionNoSpaceError",
    "MissionResult",
    "MissionTimeoutError",
    "MissionUploadError",
    "MissionVerifyError",
    "MissionWrongSenderError",
    "RetryPolicy",
    "SetCurrentResult",
    "Transport",
    "TransportClosedError",
    "UploadResult",
    "connect",
    "memory_pair",
]
