"""scalar results of measurements: result pointers, channel statistics and onset orders

Revision ID: 0005
Revises: 0004
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0005"
down_revision = "0004"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("measurements") as batch:
        batch.add_column(
            sa.Column("n_scalars", sa.Integer(), nullable=False, server_default=sa.text("0"))
        )
    op.create_table(
        "measurement_scalars",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("measurement_id", sa.String(36), nullable=False),
        sa.Column("position", sa.Integer(), nullable=False),
        sa.Column("name", sa.String(80), nullable=False),
        sa.Column("kind", sa.String(16), nullable=False),
        sa.Column("setup", sa.String(32), nullable=False),
        sa.Column("pointer", sa.String(255), nullable=True),
        sa.Column("channel", sa.String(80), nullable=True),
        sa.Column("statistic", sa.String(16), nullable=True),
        sa.Column("value", sa.Double(), nullable=True),
        sa.Column("unit", sa.String(16), nullable=False),
        sa.Column("sigma", sa.Double(), nullable=False),
        sa.Column("events", sa.JSON(), nullable=True),
        sa.Column("source", sa.String(255), nullable=False),
        sa.PrimaryKeyConstraint("id", name="pk_measurement_scalars"),
        sa.ForeignKeyConstraint(
            ["measurement_id"],
            ["measurements.id"],
            name="fk_measurement_scalars_measurement_id_measurements",
            ondelete="CASCADE",
        ),
        sa.UniqueConstraint(
            "measurement_id", "name", name="uq_measurement_scalars_measurement_id_name"
        ),
    )


def downgrade() -> None:
    op.drop_table("measurement_scalars")
    with op.batch_alter_table("measurements") as batch:
        batch.drop_column("n_scalars")
