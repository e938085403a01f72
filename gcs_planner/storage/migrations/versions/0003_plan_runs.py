"""Plan runs of scale-out mode: the run token, worker and lease of a plan on a Celery worker, how
many runs it has started, and its kind: "plan" (run by the plan workers) or "replan" (a re-plan
of a flying vehicle, run where the vehicle's link is). Every new column is nullable or has a
server default, so existing rows need nothing but their kind, which their request tells.

Revision ID: 0003
Revises: 0002
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0003"
down_revision: str | None = "0002"
branch_labels: str | None = None
depends_on: str | None = None


def upgrade() -> None:
    op.add_column("plans", sa.Column("run_token", sa.Text))
    op.add_column("plans", sa.Column("worker", sa.Text))
    op.add_column("plans", sa.Column("lease_until", sa.Float))
    op.add_column(
        "plans", sa.Column("attempts", sa.Integer, nullable=False, server_default="0")
    )
    op.add_column("plans", sa.Column("kind", sa.Text, nullable=False, server_default="plan"))
    # A re-plan's request has a top-level "replan" object (json.dumps: `"replan": {`); inside
    # any string a quote is escaped, so nothing else matches.
    op.execute("""UPDATE plans SET kind = 'replan' WHERE request_json LIKE '%"replan": {%'""")


def downgrade() -> None:
    with op.batch_alter_table("plans") as batch:
        for column in ("kind", "attempts", "lease_until", "worker", "run_token"):
            batch.drop_column(column)
