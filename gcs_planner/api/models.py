"""Request (`XCreate`) and response (`XPublic`) models of the HTTP API."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from gcs_planner.planning.scenario import (
    BuiltinTerrain,
    GridTerrain,
    Scenario,
    StoredTerrain,
    SyntheticTerrain,
)

PlanStatus = Literal["queued", "running", "feasible", "infeasible", "failed", "cancelled"]
UploadStatus = Literal["queued", "running", "verified", "failed"]
FILE_TERRAIN_REFUSED = (
    "a terrain file path is not accepted over HTTP: upload the DEM to POST /v1/terrains "
    'and use {"id": "<terrain id>"}'
)


class _Create(BaseModel):
    model_config = ConfigDict(extra="forbid")


class HttpScenario(Scenario):
    """A scenario v1 as the API takes it: any terrain but `{"file": ...}`."""

    terrain: GridTerrain | SyntheticTerrain | BuiltinTerrain | StoredTerrain

    @field_validator("terrain", mode="before")
    @classmethod
    def _no_server_files(cls, value: Any) -> Any:
        if isinstance(value, dict) and "file" in value:
            raise ValueError(FILE_TERRAIN_REFUSED)
        return value


class MissionCreate(_Create):
    """How the planned path becomes a mission (the same options as `gcs-planner plan`)."""

    autopilot: Literal["ardupilot", "px4"] = "ardupilot"
    alt_frame: Literal["relative", "amsl", "terrain"] | None = Field(
        default="relative", description="altitude frame; null for the autopilot's default"
    )
    speed_m_s: float | None = Field(default=12.0, gt=0, le=100)
    acceptance_radius_m: float = Field(default=2.0, ge=0, le=1000)
    end: Literal["rtl", "land", "none"] = "rtl"


class PlanCreate(_Create):
    scenario: HttpScenario
    algorithm: Literal["ipso", "pso", "ldwpso", "cpso"] = "ipso"
    particles: int = Field(default=500, ge=2)
    iterations: int = Field(default=200, ge=1)
    nodes: int = Field(default=20, ge=2)
    seed: int = Field(default=1, ge=0, le=2**32 - 1)
    mission: MissionCreate = MissionCreate()


class PlanCreated(BaseModel):
    id: str
    status: PlanStatus


class Progress(BaseModel):
    iteration: int
    of: int
    best_cost: float | None


class PlanSummary(BaseModel):
    id: str
    name: str = Field(description="the scenario's name")
    status: PlanStatus
    created_at: str
    updated_at: str
    progress: Progress
    error: str | None


class PlanPublic(PlanSummary):
    request: dict[str, Any]
    report: dict[str, Any] | None
    exports: list[str] = Field(description="names of the downloads this plan has")


class PlanPage(BaseModel):
    items: list[PlanSummary]
    total: int
    limit: int
    offset: int


class PlanEvent(BaseModel):
    """The data of one server-sent event of `GET /v1/plans/{id}/events`."""

    status: PlanStatus
    iteration: int = 0
    of: int = 0
    best_cost: float | None = None
    error: str | None = None


class TerrainPublic(BaseModel):
    id: str
    created_at: str
    filename: str
    rows: int
    cols: int
    cells: int
    cell_x_m: float
    cell_y_m: float
    min_m: float
    max_m: float


class VehiclePublic(BaseModel):
    name: str
    profile: str
    target_system: int
    target_component: int


class UploadCreate(_Create):
    vehicle: str = Field(min_length=1, max_length=64)


class UploadCreated(BaseModel):
    id: str
    status: UploadStatus


class Readback(BaseModel):
    """The vehicle's mission read back after the upload, compared with what was sent."""

    matches: bool
    items_sent: int
    items_read: int | None
    skipped_seqs: list[int]
    differences: list[str]


class UploadPublic(BaseModel):
    id: str
    plan_id: str
    vehicle: str
    status: UploadStatus
    created_at: str
    updated_at: str
    ack_code: int | None = Field(description="MISSION_ACK code when the vehicle refused")
    ack_name: str | None
    timed_out: bool
    error: str | None
    readback: Readback | None


class Health(BaseModel):
    status: Literal["ok"]


class Readiness(BaseModel):
    status: Literal["ready", "not ready"]
    database: bool
    workers: bool


class ErrorMessage(BaseModel):
    detail: str
