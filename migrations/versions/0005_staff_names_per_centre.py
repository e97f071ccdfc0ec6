"""staff user names unique per centre, not across centres (issue 17: no user-name oracle)

An admin adding a caregiver learnt from 409 username_taken that some other centre had that name.
Sign-in still takes only the name and the password (server/auth.py `authenticate`).

Revision ID: 0005
Revises: 0004
Create Date: 2026-12-20
"""

from __future__ import annotations

from alembic import op

revision = "0005"
down_revision = "0004"
branch_labels = None
depends_on = None

# 0001 left the unique constraint on staff.username unnamed; on SQLite, batch mode finds it by this
# convention (PostgreSQL named it staff_username_key itself).
NAMING = {"uq": "uq_%(table_name)s_%(column_0_name)s"}


def _old_constraint() -> str:
    return "staff_username_key" if op.get_bind().dialect.name == "postgresql" else "uq_staff_username"


def upgrade() -> None:
    with op.batch_alter_table("staff", naming_convention=NAMING) as batch_op:
        batch_op.drop_constraint(_old_constraint(), type_="unique")
        batch_op.create_unique_constraint("uq_staff_centre_username", ["centre_id", "username"])
        batch_op.create_index("ix_staff_username", ["username"])


def downgrade() -> None:
    with op.batch_alter_table("staff", naming_convention=NAMING) as batch_op:
        batch_op.drop_index("ix_staff_username")
        batch_op.drop_constraint("uq_staff_centre_username", type_="unique")
        batch_op.create_unique_constraint(_old_constraint(), ["username"])
