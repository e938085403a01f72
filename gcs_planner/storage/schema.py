"""The tables, in SQLAlchemy Core, for SQLite and PostgreSQL alike.

The column names and types are those of the first (raw `sqlite3`) release, so its database files
upgrade in place; the Alembic migrations in `gcs_planner.storage.migrations` create the same tables.
Timestamps are ISO 8601 UTC text (`utc_now_iso`), which sorts in time order on both databases.
"""

from __future__ import annotations

import sqlalchemy as sa

metadata = sa.MetaData()

terrains = sa.Table(
    "terrains",
    metadata,
    sa.Column("id", sa.Text, primary_key=True),
    sa.Column("created_at", sa.Text, nullable=False),
    sa.Column("filename", sa.Text, nullable=False),
    sa.Column("cell_size_m", sa.Float),
    sa.Column("rows", sa.Integer, nullable=False),
    sa.Column("cols", sa.Integer, nullable=False),
    sa.Column("cell_x_m", sa.Float, nullable=False),
    sa.Column("cell_y_m", sa.Float, nullable=False),
    sa.Column("min_m", sa.Float, nullable=False),
    sa.Column("max_m", sa.Float, nullable=False),
    sa.Column("data", sa.LargeBinary, nullable=False),
)

plans = sa.Table(
    "plans",
    metadata,
    sa.Column("seq", sa.Integer, primary_key=True, autoincrement=True),
    sa.Column("id", sa.Text, nullable=False, unique=True),
    sa.Column("created_at", sa.Text, nullable=False),
    sa.Column("updated_at", sa.Text, nullable=False),
    sa.Column("status", sa.Text, nullable=False),
    sa.Column("request_json", sa.Text, nullable=False),
    sa.Column("progress_iteration", sa.Integer, nullable=False, server_default="0"),
    sa.Column("progress_of", sa.Integer, nullable=False, server_default="0"),
    sa.Column("progress_best_cost", sa.Float),
    sa.Column("cancel_requested", sa.Boolean, nullable=False, server_default=sa.false()),
    sa.Column("report_json", sa.Text),
    sa.Column("error", sa.Text),
    # scale-out mode (migration 0003): the run that holds a plan on a Celery worker
    sa.Column("run_token", sa.Text),  # only this run may store progress and the final result
    sa.Column("worker", sa.Text),  # "<celery node>/<pid>" of the process running it
    sa.Column("lease_until", sa.Float),  # Unix time; renewed while it runs, else it is run again
    sa.Column("attempts", sa.Integer, nullable=False, server_default="0"),  # runs started
    sa.Column("kind", sa.Text, nullable=False, server_default="plan"),  # or "replan" (vehicles)
    sa.Index("plans_status", "status"),  # the first release's name
    sqlite_autoincrement=True,
)

plan_artifacts = sa.Table(
    "plan_artifacts",
    metadata,
    sa.Column("plan_id", sa.Text, sa.ForeignKey("plans.id", ondelete="CASCADE"), primary_key=True),
    sa.Column("name", sa.Text, primary_key=True),
    sa.Column("content", sa.LargeBinary, nullable=False),
)

uploads = sa.Table(
    "uploads",
    metadata,
    sa.Column("seq", sa.Integer, primary_key=True, autoincrement=True),
    sa.Column("id", sa.Text, nullable=False, unique=True),
    sa.Column("plan_id", sa.Text, sa.ForeignKey("plans.id", ondelete="CASCADE"), nullable=False),
    sa.Column("vehicle", sa.Text, nullable=False),
    sa.Column("created_at", sa.Text, nullable=False),
    sa.Column("updated_at", sa.Text, nullable=False),
    sa.Column("status", sa.Text, nullable=False),
    sa.Column("ack_code", sa.Integer),
    sa.Column("ack_name", sa.Text),
    sa.Column("timed_out", sa.Boolean, nullable=False, server_default=sa.false()),
    sa.Column("error", sa.Text),
    sa.Column("items_sent", sa.Integer),
    sa.Column("readback_json", sa.Text),
    sqlite_autoincrement=True,
)

audit = sa.Table(
    "audit",
    metadata,
    sa.Column("seq", sa.Integer, primary_key=True, autoincrement=True),
    sa.Column("at", sa.Text, nullable=False),
    sa.Column("actor", sa.Text, nullable=False),
    sa.Column("role", sa.Text, nullable=False),
    sa.Column("method", sa.Text, nullable=False),
    sa.Column("path", sa.Text, nullable=False),
    sa.Column("action", sa.Text, nullable=False),
    sa.Column("vehicle", sa.Text),
    sa.Column("status_code", sa.Integer, nullable=False),
    sa.Column("outcome", sa.Text, nullable=False),
    sa.Index("audit_at", "at"),
    sqlite_autoincrement=True,
)
