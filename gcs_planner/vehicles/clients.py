"""Where an upload gets its `MissionClient`: the service passes its live links
(`VehicleLinks.mission_client`); `connect_directly` opens a connection of its own."""

from __future__ import annotations

from collections.abc import Callable

from gcs_planner.core.config import VehicleConfig
from mission.link.client import MissionClient, connect

MissionClients = Callable[[VehicleConfig, float], MissionClient]  # (vehicle, timeout_s)


def connect_directly(vehicle: VehicleConfig, timeout_s: float) -> MissionClient:
    """A new connection to the vehicle (closed with the client), heard within `timeout_s`."""
    return connect(
        vehicle.url,
        target_system=vehicle.target_system,
        target_component=vehicle.target_component,
        timeout_s=timeout_s,
        heartbeat_timeout_s=timeout_s,
    )
