"""The job-status vocabulary is a public interface (SQLite rows, HTTP, SSE): fixed values."""

from __future__ import annotations

from gcs_planner.api.models import PlanCreated, UploadCreated
from gcs_planner.jobs.status import ACTIVE_STATUSES, FINAL_STATUSES, JobStatus, UploadStatus


def test_the_status_values_are_the_published_ones() -> None:
    assert [status.value for status in JobStatus] == [
        "queued",
        "running",
        "feasible",
        "infeasible",
        "failed",
        "cancelled",
    ]
    assert [status.value for status in UploadStatus] == ["queued", "running", "verified", "failed"]
    assert set(ACTIVE_STATUSES) | set(FINAL_STATUSES) == set(JobStatus)
    assert [status for status in JobStatus if status.finished] == list(FINAL_STATUSES)


def test_the_api_models_serve_the_same_vocabulary() -> None:
    plan = PlanCreated.model_validate({"id": "p", "status": "cancelled"})
    assert plan.status is JobStatus.CANCELLED
    assert plan.model_dump(mode="json") == {"id": "p", "status": "cancelled"}
    upload = UploadCreated.model_validate({"id": "u", "status": "verified"})
    assert upload.status is UploadStatus.VERIFIED
    schema = PlanCreated.model_json_schema()
    assert schema["$defs"]["JobStatus"]["enum"] == [status.value for status in JobStatus]
