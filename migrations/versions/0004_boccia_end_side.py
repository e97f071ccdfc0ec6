"""the winning side of each boccia end (a player alone plays both sides)

Revision ID: 0004
Revises: 0003
Create Date: 2026-12-13
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0004"
down_revision = "0003"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("boccia_ends", schema=None) as batch_op:
        batch_op.add_column(sa.Column("winner_side", sa.String(length=8), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("boccia_ends", schema=None) as batch_op:
        batch_op.drop_column("winner_side")
