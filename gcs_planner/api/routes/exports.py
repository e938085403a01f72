"""Downloads of a finished plan: the mission files, the path and the plot."""

from __future__ import annotations

from dataclasses import dataclass

from fastapi import APIRouter, HTTPException, Response, status

from gcs_planner.api.deps import PlanDep, ServiceDep
from gcs_planner.api.models import ErrorMessage

router = APIRouter(prefix="/v1/plans", tags=["exports"])


@dataclass(frozen=True)
class Export:
    name: str
    media_type: str
    suffix: str
    summary: str


EXPORTS = (
    Export("mission.waypoints", "text/plain; charset=utf-8", ".waypoints", "QGC WPL 110 mission"),
    Export("mission.plan", "application/json", ".plan", "QGroundControl .plan mission"),
    Export("path.geojson", "application/geo+json", ".geojson", "the path as GeoJSON"),
    Export("path.kml", "application/vnd.google-earth.kml+xml", ".kml", "the path as KML"),
    Export("plot.png", "image/png", ".png", "plot of terrain, threats and path"),
    Export(
        "fence.waypoints", "text/plain; charset=utf-8", "-fence.waypoints", "QGC WPL 110 geofence"
    ),
    Export("rally.waypoints", "text/plain; charset=utf-8", "-rally.waypoints", "QGC WPL 110 rally"),
)


def _download(export: Export, record: PlanDep, service: ServiceDep) -> Response:
    if not record.finished:
        raise HTTPException(
            status.HTTP_409_CONFLICT, f"plan {record.id} is {record.status}: not finished yet"
        )
    content = service.plans.artifact(record.id, export.name)
    if content is None:
        raise HTTPException(
            status.HTTP_404_NOT_FOUND, f"plan {record.id} ({record.status}) has no {export.name}"
        )
    filename = f"plan-{record.id}{export.suffix}"
    return Response(
        content,
        media_type=export.media_type,
        headers={"Content-Disposition": f'attachment; filename="{filename}"'},
    )


def _register(export: Export) -> None:
    def download(record: PlanDep, service: ServiceDep) -> Response:
        return _download(export, record, service)

    download.__name__ = "download_" + export.name.replace(".", "_")
    router.add_api_route(
        f"/{{plan_id}}/{export.name}",
        download,
        methods=["GET"],
        summary=f"Download {export.summary}",
        response_class=Response,
        responses={
            200: {"content": {export.media_type.split(";")[0]: {}}, "description": export.summary},
            404: {"model": ErrorMessage},
            409: {"model": ErrorMessage, "description": "the plan has not finished"},
        },
    )


for _export in EXPORTS:
    _register(_export)
