"""depth-camera watchers and visitor counts per centre per day (issue 20)

`depth_watchers`: a depth camera's report token (its SHA-256) issued by a centre's admin.
`visitor_days`: people seen in the play area per day and how many lingered; counts only.

Revision ID: 0006
Revises: 0005
Create Date: 2026-12-20
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0006"
down_revision = "0005"
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        "depth_watchers",
        sa.Column("id", sa.Integer(), primary_key=True),
        sa.Column("centre_id", sa.Integer(), sa.ForeignKey("centres.id", ondelete="CASCADE"), nullable=False),
        sa.Column("name", sa.String(100), nullable=False),
        sa.Column("token_hash", sa.String(64), nullable=False, unique=True),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("last_report_at", sa.DateTime(timezone=True), nullable=True),
    )
    op.create_index("ix_depth_watchers_centre_id", "depth_watchers", ["centre_id"])
    op.create_table(
        "visitor_days",
        sa.Column("id", sa.Integer(), primary_key=True),
        sa.Column("centre_id", sa.Integer(), sa.ForeignKey("centres.id", ondelete="CASCADE"), nullable=False),
        sa.Column("day", sa.Date(), nullable=False),
        sa.Column("visitors", sa.Integer(), nullable=False),
        sa.Column("interested", sa.Integer(), nullable=False),
        sa.UniqueConstraint("centre_id", "day", name="uq_visitor_days_centre_day"),
    )
    op.create_index("ix_visitor_days_centre_id", "visitor_days", ["centre_id"])


def downgrade() -> None:
    op.drop_index("ix_visitor_days_centre_id", table_name="visitor_days")
    op.drop_table("visitor_days")
    op.drop_index("ix_depth_watchers_centre_id", table_name="depth_watchers")
    op.drop_table("depth_watchers")
