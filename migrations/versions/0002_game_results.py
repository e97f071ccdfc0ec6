"""game results: session options, round / reaction time / quality, synchronisation

Revision ID: 0002
Revises: 0001
Create Date: 2026-12-12
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0002"
down_revision = "0001"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("sessions", schema=None) as batch_op:
        batch_op.add_column(sa.Column("options", sa.JSON(), nullable=True))
    with op.batch_alter_table("exercise_results", schema=None) as batch_op:
        batch_op.add_column(sa.Column("round", sa.Integer(), nullable=True))
        batch_op.add_column(sa.Column("reaction_time_s", sa.Float(), nullable=True))
        batch_op.add_column(sa.Column("quality", sa.Float(), nullable=True))
    op.create_table(
        "sync_results",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("session_id", sa.Integer(), nullable=False),
        sa.Column("participant_a", sa.Integer(), nullable=False),
        sa.Column("participant_b", sa.Integer(), nullable=False),
        sa.Column("round", sa.Integer(), nullable=False),
        sa.Column("correlation", sa.Float(), nullable=True),
        sa.Column("lag_s", sa.Float(), nullable=True),
        sa.Column("angle_dtw", sa.Float(), nullable=True),
        sa.Column("beat_locking_a", sa.Float(), nullable=True),
        sa.Column("beat_locking_b", sa.Float(), nullable=True),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(["participant_a"], ["participants.id"], ondelete="CASCADE"),
        sa.ForeignKeyConstraint(["participant_b"], ["participants.id"], ondelete="CASCADE"),
        sa.ForeignKeyConstraint(["session_id"], ["sessions.id"], ondelete="CASCADE"),
        sa.PrimaryKeyConstraint("id"),
    )
    with op.batch_alter_table("sync_results", schema=None) as batch_op:
        batch_op.create_index(batch_op.f("ix_sync_results_session_id"), ["session_id"], unique=False)


def downgrade() -> None:
    with op.batch_alter_table("sync_results", schema=None) as batch_op:
        batch_op.drop_index(batch_op.f("ix_sync_results_session_id"))
    op.drop_table("sync_results")
    with op.batch_alter_table("exercise_results", schema=None) as batch_op:
        batch_op.drop_column("quality")
        batch_op.drop_column("reaction_time_s")
        batch_op.drop_column("round")
    with op.batch_alter_table("sessions", schema=None) as batch_op:
        batch_op.drop_column("options")
