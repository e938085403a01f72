"""The names the options accept, spelled out here so that `--help` needs no heavy import.

Each tuple mirrors a registry elsewhere (the swarm's ALGORITHMS, the mission profiles, ...);
tests/gcs_planner/cli/test_help.py checks that they agree.
"""

from __future__ import annotations

ALGORITHMS = ("cpso", "ipso", "ldwpso", "pso")  # gcs_planner.planning.swarm.ALGORITHMS
AUTOPILOTS = ("ardupilot", "px4")  # mission.profiles.PROFILES and mission.mock.PROFILES
ALT_FRAMES = ("relative", "amsl", "terrain")  # mission.frames.AltFrame
END_ACTIONS = ("rtl", "land", "none")  # mission.options.EndAction
MISSION_TYPES = ("mission", "fence", "rally")  # mission.items.MissionType, by name
LOG_LEVELS = ("critical", "error", "warning", "info", "debug")  # uvicorn's
