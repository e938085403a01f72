"""Persistence for the service (SQLAlchemy 2 Core on SQLite or PostgreSQL, Alembic migrations):
plans, artifacts, terrains, uploads and the audit trail."""
