"""Alembic migrations of the service's database (see `gcs_planner.storage.migrate`)."""
