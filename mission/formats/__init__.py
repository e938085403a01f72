"""Mission file formats: pure text <-> item functions, and file entry points by extension."""

from mission.formats.errors import MissionFormatError, PlanFormatError, WaypointsFormatError
from mission.formats.files import load_mission_file, mission_format, save_mission_file
from mission.formats.geojson import path_geojson
from mission.formats.kml import path_kml
from mission.formats.map_points import MapPoint, map_points
from mission.formats.qgc_plan import PlanFile, dump_plan, read_plan, write_plan
from mission.formats.waypoints import read_waypoints, write_waypoints

__all__ = [
    "MapPoint",
    "MissionFormatError",
    "PlanFile",
    "PlanFormatError",
    "WaypointsFormatError",
    "dump_plan",
    "load_mission_file",
    "map_points",
    "mission_format",
    "path_geojson",
    "path_kml",
    "read_plan",
    "read_waypoints",
    "save_mission_file",
    "write_plan",
    "write_waypoints",
]
