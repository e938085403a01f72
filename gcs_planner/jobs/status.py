"""The one vocabulary of job states: plan jobs and mission uploads, as stored and as served.

The values are a public interface (SQLite rows, HTTP responses, SSE events): never rename them.
The planner's own result status (`gcs_planner.planning`) is a separate, differently named thing.
"""

from __future__ import annotations

from enum import StrEnum


class JobStatus(StrEnum):
    """A plan job: `queued` -> `running` -> one of the four final statuses."""

    QUEUED = "queued"
    RUNNING = "running"
    FEASIBLE = "feasible"
    INFEASIBLE = "infeasible"
    FAILED = "failed"
    CANCELLED = "cancelled"

    @property
    def finished(self) -> bool:
        return self in FINAL_STATUSES


class UploadStatus(StrEnum):
    """A mission upload: `queued` -> `running` -> `verified` or `failed`."""

    QUEUED = "queued"
    RUNNING = "running"
    VERIFIED = "verified"
    FAILED = "failed"


ACTIVE_STATUSES = (JobStatus.QUEUED, JobStatus.RUNNING)
FINAL_STATUSES = (JobStatus.FEASIBLE, JobStatus.INFEASIBLE, JobStatus.FAILED, JobStatus.CANCELLED)
