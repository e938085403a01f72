"""Request (`XCreate`) and response (`XPublic`) models of the HTTP API."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from gcs_planner.jobs.status import JobStatus, UploadStatus
from gcs_planner.planning import defaults as plan_defaults
from gcs_planner.planning.scenario import (
    BuiltinTerrain,
    GridTerrain,
    Scenario,
    StoredTerrain,
    SyntheticTerrain,
    Threat,
)

PlanStatus = JobStatus  # the one job-status vocabulary, shared with storage and the pool
FILE_TERRAIN_REFUSED = (
    "a terrain file path is not accepted over HTTP: upload the DEM to POST /v1/terrains "
    'and use {"id": "<terrain id>"}'
)


class _Create(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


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
    particles: int = Field(default=plan_defaults.PARTICLES, ge=plan_defaults.MIN_PARTICLES)
    iterations: int = Field(default=plan_defaults.ITERATIONS, ge=plan_defaults.MIN_ITERATIONS)
    nodes: int = Field(default=plan_defaults.NODES, ge=plan_defaults.MIN_NODES)
    seed: int = Field(
        default=plan_defaults.SEED, ge=plan_defaults.MIN_SEED, le=plan_defaults.MAX_SEED
    )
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
    best_path: list[list[float]] | None = Field(
        default=None,
        description="the current best path's free nodes, [x_m, y_m] each (some progress events)",
    )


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


VehicleCommand = Literal["arm", "disarm", "start", "hold", "resume", "rtl", "land", "set_current"]


class PositionPublic(BaseModel):
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    alt_rel_m: float


class VelocityPublic(BaseModel):
    north: float
    east: float
    down: float


class MissionProgressPublic(BaseModel):
    current_seq: int | None
    total: int | None = Field(description="items on the vehicle; null when it does not say")
    state: str = Field(description="MISSION_STATE name, lower case (unknown when not sent)")


class BatteryPublic(BaseModel):
    voltage_v: float | None
    remaining_pct: int | None


class FencePublic(BaseModel):
    breached: bool
    breach_count: int


class VehicleStatePublic(BaseModel):
    """What the vehicle last said; null where it never said."""

    connected: bool = Field(description="a heartbeat within 3 s")
    last_heartbeat_s: float | None = Field(description="age of the last heartbeat, seconds")
    autopilot: str | None
    vehicle_type: str | None
    armed: bool | None
    mode: str | None = Field(description="the flight mode's name, per autopilot")
    position: PositionPublic | None
    velocity_m_s: VelocityPublic | None
    heading_deg: float | None
    mission: MissionProgressPublic
    last_reached_seq: int | None
    battery: BatteryPublic
    fence: FencePublic


class VehicleLinkPublic(BaseModel):
    open: bool = Field(description="the service holds an open link to the vehicle")
    opens: int = Field(description="how many times the link was opened since the service started")
    error: str | None = Field(description="why it is not open, or why it was last reopened")


class VehicleDetail(VehiclePublic):
    link: VehicleLinkPublic
    state: VehicleStatePublic


class VehicleEvent(VehicleStatePublic):
    """The data of one server-sent event of `GET /v1/vehicles/{name}/events`."""

    changed: list[str] = Field(description="the watched fields that changed (change events)")


class TrackPointPublic(BaseModel):
    t_s: float = Field(description="UNIX time the service received the position, seconds")
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    alt_rel_m: float


class VehicleTrack(BaseModel):
    vehicle: str
    now_s: float = Field(description="the service's UNIX time: pass it as since_s next time")
    capacity: int = Field(description="the most positions the service keeps")
    points: list[TrackPointPublic]


class CommandCreate(_Create):
    command: VehicleCommand
    seq: int | None = Field(
        default=None, ge=0, le=65535, description="set_current only: the item to fly next"
    )


class CommandResult(BaseModel):
    vehicle: str
    command: VehicleCommand
    mav_command: str = Field(description="the MAVLink command sent, e.g. COMPONENT_ARM_DISARM")
    result: str = Field(description="the COMMAND_ACK result name")
    attempts: int
    via: str = Field(description="COMMAND_LONG, or MISSION_SET_CURRENT (legacy fallback)")


class CommandRefusal(BaseModel):
    detail: str
    result: str | None = Field(description="the COMMAND_ACK result name (MAV_RESULT)")


UploadPartName = Literal["mission", "fence", "rally"]


class UploadCreate(_Create):
    vehicle: str = Field(min_length=1, max_length=64)
    parts: list[UploadPartName] | None = Field(
        default=None,
        min_length=1,
        max_length=3,
        description="which lists to upload, each with its mission_type (default: every part "
        "the plan has; uploaded in the order mission, fence, rally)",
    )

    @field_validator("parts")
    @classmethod
    def _distinct(cls, parts: list[str] | None) -> list[str] | None:
        if parts is not None and len(set(parts)) != len(parts):
            raise ValueError("must not name a part twice")
        return parts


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


class UploadPart(BaseModel):
    """One part of an upload: uploaded with its mission_type and verified by read-back."""

    part: UploadPartName
    mission_type: int
    status: Literal["verified", "failed", "not_sent"]
    items: int = Field(description="items in the part")
    items_sent: int | None
    ack_code: int | None = None
    ack_name: str | None = None
    timed_out: bool = False
    error: str | None = None
    readback: Readback | None = None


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
    parts: list[UploadPart] = Field(default_factory=list, description="the outcome per part")


ReplanOutcome = Literal["rerouted", "not_needed", "infeasible", "failed"]


class ReplanCreate(_Create):
    """A re-plan of a plan flown by `vehicle`; an unset budget field takes the fast re-plan
    budget (`gcs_planner.replan.planning.FAST_BUDGET`)."""

    vehicle: str = Field(min_length=1, max_length=64)
    add_threats: list[Threat] = Field(default_factory=list, max_length=1000)
    remove_threats: list[Annotated[int, Field(ge=0)]] = Field(
        default_factory=list, max_length=1000, description="indices of the plan's threats"
    )
    upload: bool = Field(default=True, description="replace the vehicle's mission in flight")
    algorithm: Literal["ipso", "pso", "ldwpso", "cpso"] | None = None
    particles: int | None = Field(default=None, ge=plan_defaults.MIN_PARTICLES)
    iterations: int | None = Field(default=None, ge=plan_defaults.MIN_ITERATIONS)
    nodes: int | None = Field(default=None, ge=plan_defaults.MIN_NODES)
    seed: int | None = Field(default=None, ge=plan_defaults.MIN_SEED, le=plan_defaults.MAX_SEED)


class ThreatsReport(_Create):
    """Threats reported by an operator or a sensor, in the scenario's local frame."""

    threats: list[Threat] = Field(min_length=1, max_length=1000)


class ThreatsAnswer(BaseModel):
    outcome: Literal["replanning", "not_needed"]
    vehicle: str
    plan_id: str = Field(description="the plan last uploaded (verified) to the vehicle")
    id: str | None = Field(default=None, description="the re-plan (a new plan) when started")
    status: PlanStatus | None = None
    conflict: dict[str, Any] | None = Field(
        default=None, description="the first remaining leg entering a new collision zone"
    )


class Health(BaseModel):
    status: Literal["ok"]


class Readiness(BaseModel):
    status: Literal["ready", "not ready"]
    database: bool
    workers: bool


class ErrorMessage(BaseModel):
    detail: str
