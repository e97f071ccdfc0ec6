"""range of motion per exercise, caregiver notes, boccia throws and ends

Revision ID: 0003
Revises: 0002
Create Date: 2026-12-13
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0003"
down_revision = "0002"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("exercise_results", schema=None) as batch_op:
        batch_op.add_column(sa.Column("range_of_motion", sa.JSON(), nullable=True))
    op.create_table(
        "caregiver_notes",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("participant_id", sa.Integer(), nullable=False),
        sa.Column("author_id", sa.Integer(), nullable=True),
        sa.Column("text", sa.Text(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(["participant_id"], ["participants.id"], ondelete="CASCADE"),
        sa.ForeignKeyConstraint(["author_id"], ["staff.id"], ondelete="SET NULL"),
        sa.PrimaryKeyConstraint("id"),
    )
    op.create_index("ix_caregiver_notes_participant_id", "caregiver_notes", ["participant_id"])
    op.create_table(
        "boccia_throws",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("session_id", sa.Integer(), nullable=False),
        sa.Column("participant_id", sa.Integer(), nullable=False),
        sa.Column("end_no", sa.Integer(), nullable=False),
        sa.Column("throw_no", sa.Integer(), nullable=False),
        sa.Column("ball", sa.String(length=20), nullable=False),
        sa.Column("distance_m", sa.Float(), nullable=True),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(["session_id"], ["sessions.id"], ondelete="CASCADE"),
        sa.ForeignKeyConstraint(["participant_id"], ["participants.id"], ondelete="CASCADE"),
        sa.PrimaryKeyConstraint("id"),
    )
    op.create_index("ix_boccia_throws_session_id", "boccia_throws", ["session_id"])
    op.create_index("ix_boccia_throws_participant_id", "boccia_throws", ["participant_id"])
    op.create_table(
        "boccia_ends",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("session_id", sa.Integer(), nullable=False),
        sa.Column("end_no", sa.Integer(), nullable=False),
        sa.Column("winner_participant_id", sa.Integer(), nullable=True),
        sa.Column("points", sa.Integer(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(["session_id"], ["sessions.id"], ondelete="CASCADE"),
        sa.ForeignKeyConstraint(["winner_participant_id"], ["participants.id"], ondelete="CASCADE"),
        sa.PrimaryKeyConstraint("id"),
    )
    op.create_index("ix_boccia_ends_session_id", "boccia_ends", ["session_id"])


def downgrade() -> None:
    op.drop_index("ix_boccia_ends_session_id", table_name="boccia_ends")
    op.drop_table("boccia_ends")
    op.drop_index("ix_boccia_throws_participant_id", table_name="boccia_throws")
    op.drop_index("ix_boccia_throws_session_id", table_name="boccia_throws")
    op.drop_table("boccia_throws")
    op.drop_index("ix_caregiver_notes_participant_id", table_name="caregiver_notes")
    op.drop_table("caregiver_notes")
    with op.batch_alter_table("exercise_results", schema=None) as batch_op:
        batch_op.drop_column("range_of_motion")
