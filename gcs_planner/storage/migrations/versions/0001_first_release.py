"""The first release's schema: terrains, plans, plan_artifacts, uploads.

Revision ID: 0001
Revises: none
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0001"
down_revision: str | None = None
branch_labels: str | None = None
depends_on: str | None = None


def upgrade() -> None:
    op.create_table(
        "terrains",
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
    op.create_table(
        "plans",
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
        sqlite_autoincrement=True,
    )
    op.create_index("plans_status", "plans", ["status"])
    op.create_table(
        "plan_artifacts",
        sa.Column(
            "plan_id", sa.Text, sa.ForeignKey("plans.id", ondelete="CASCADE"), primary_key=True
        ),
        sa.Column("name", sa.Text, primary_key=True),
        sa.Column("content", sa.LargeBinary, nullable=False),
    )
    op.create_table(
        "uploads",
        sa.Column("seq", sa.Integer, primary_key=True, autoincrement=True),
        sa.Column("id", sa.Text, nullable=False, unique=True),
        sa.Column(
            "plan_id", sa.Text, sa.ForeignKey("plans.id", ondelete="CASCADE"), nullable=False
        ),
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


def downgrade() -> None:
    for table in ("uploads", "plan_artifacts", "plans", "terrains"):
        op.drop_table(table)
