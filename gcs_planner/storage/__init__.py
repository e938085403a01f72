"""SQLite persistence for the service: plans, artifacts, terrains and uploads (sqlite3, WAL)."""
