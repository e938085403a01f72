"""The mock autopilot: ArduPilot/PX4 mission-protocol behaviour with seeded link faults."""

from mission.mock.autopilot import DEFAULT_HOME, MockAutopilot
from mission.mock.profiles import ARDUPILOT, PROFILES, PX4, Profile
from mission.mock.reject import parse_reject
from mission.mock.server import NO_ANSWER, MissionServer

__all__ = [
    "ARDUPILOT",
    "DEFAULT_HOME",
    "NO_ANSWER",
    "PROFILES",
    "PX4",
    "MissionServer",
    "MockAutopilot",
    "Profile",
    "parse_reject",
]
