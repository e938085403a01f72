"""gcs-planner: plan safe UAV paths with IPSO and turn them into MAVLink missions."""

__version__ = "0.1.0"
