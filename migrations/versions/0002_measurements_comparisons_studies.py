"""measurements and their channels, comparisons, studies and study revisions

Revision ID: 0002
Revises: 0001
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0002"
down_revision = "0001"
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        "measurements",
        sa.Column("id", sa.String(36), nullable=False),
        sa.Column("tenant_id", sa.Integer(), nullable=False),
        sa.Column("name", sa.String(200), nullable=True),
        sa.Column("format", sa.String(32), nullable=False),
        sa.Column("source_filename", sa.String(255), nullable=True),
        sa.Column("sha256", sa.String(64), nullable=False),
        sa.Column("n_channels", sa.Integer(), nullable=False),
        sa.Column("mapping", sa.JSON(), nullable=True),
        sa.Column("created_at", sa.DateTime(), nullable=False),
        sa.PrimaryKeyConstraint("id", name="pk_measurements"),
        sa.ForeignKeyConstraint(
            ["tenant_id"], ["tenants.id"], name="fk_measurements_tenant_id_tenants"
        ),
    )
    op.create_index("ix_measurements_tenant_id_id", "measurements", ["tenant_id", "id"])
    op.create_table(
        "measurement_channels",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("measurement_id", sa.String(36), nullable=False),
        sa.Column("position", sa.Integer(), nullable=False),
        sa.Column("name", sa.String(80), nullable=False),
        sa.Column("unit", sa.String(16), nullable=False),
        sa.Column("cfc", sa.Double(), nullable=True),
        sa.Column("sigma", sa.Double(), nullable=True),
        sa.Column("source", sa.String(255), nullable=False),
        sa.Column("dtype", sa.String(8), nullable=False),
        sa.Column("length", sa.Integer(), nullable=False),
        sa.Column("n_repeats", sa.Integer(), nullable=False),
        sa.Column("sha256", sa.String(64), nullable=False),
        sa.Column("time_data", sa.LargeBinary(), nullable=False),
        sa.Column("values_data", sa.LargeBinary(), nullable=False),
        sa.Column("repeats_data", sa.LargeBinary(), nullable=False),
        sa.PrimaryKeyConstraint("id", name="pk_measurement_channels"),
        sa.ForeignKeyConstraint(
            ["measurement_id"],
            ["measurements.id"],
            name="fk_measurement_channels_measurement_id_measurements",
            ondelete="CASCADE",
        ),
        sa.UniqueConstraint(
            "measurement_id", "name", name="uq_measurement_channels_measurement_id_name"
        ),
    )
    op.create_table(
        "comparisons",
        sa.Column("id", sa.String(36), nullable=False),
        sa.Column("tenant_id", sa.Integer(), nullable=False),
        sa.Column("measurement_id", sa.String(36), nullable=False),
        sa.Column("job_id", sa.String(36), nullable=False),
        sa.Column("model_job_id", sa.String(36), nullable=True),
        sa.Column("spec", sa.JSON(), nullable=True),
        sa.Column("options", sa.JSON(), nullable=False),
        sa.Column("created_at", sa.DateTime(), nullable=False),
        sa.PrimaryKeyConstraint("id", name="pk_comparisons"),
        sa.ForeignKeyConstraint(
            ["tenant_id"], ["tenants.id"], name="fk_comparisons_tenant_id_tenants"
        ),
        sa.ForeignKeyConstraint(
            ["measurement_id"],
            ["measurements.id"],
            name="fk_comparisons_measurement_id_measurements",
        ),
        sa.ForeignKeyConstraint(["job_id"], ["jobs.id"], name="fk_comparisons_job_id_jobs"),
        sa.ForeignKeyConstraint(
            ["model_job_id"], ["jobs.id"], name="fk_comparisons_model_job_id_jobs"
        ),
    )
    op.create_index("ix_comparisons_tenant_id_id", "comparisons", ["tenant_id", "id"])
    op.create_index("ix_comparisons_measurement_id", "comparisons", ["measurement_id"])
    op.create_index("ix_comparisons_job_id", "comparisons", ["job_id"])
    op.create_table(
        "studies",
        sa.Column("id", sa.String(36), nullable=False),
        sa.Column("tenant_id", sa.Integer(), nullable=False),
        sa.Column("measurement_id", sa.String(36), nullable=False),
        sa.Column("name", sa.String(200), nullable=True),
        sa.Column("spec", sa.JSON(), nullable=False),
        sa.Column("options", sa.JSON(), nullable=False),
        sa.Column("created_at", sa.DateTime(), nullable=False),
        sa.PrimaryKeyConstraint("id", name="pk_studies"),
        sa.ForeignKeyConstraint(["tenant_id"], ["tenants.id"], name="fk_studies_tenant_id_tenants"),
        sa.ForeignKeyConstraint(
            ["measurement_id"], ["measurements.id"], name="fk_studies_measurement_id_measurements"
        ),
    )
    op.create_index("ix_studies_tenant_id_id", "studies", ["tenant_id", "id"])
    op.create_table(
        "study_revisions",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("study_id", sa.String(36), nullable=False),
        sa.Column("n", sa.Integer(), nullable=False),
        sa.Column("effects", sa.JSON(), nullable=False),
        sa.Column("spec_patch", sa.JSON(), nullable=True),
        sa.Column("spec", sa.JSON(), nullable=False),
        sa.Column("note", sa.Text(), nullable=True),
        sa.Column("comparison_id", sa.String(36), nullable=False),
        sa.Column("created_at", sa.DateTime(), nullable=False),
        sa.PrimaryKeyConstraint("id", name="pk_study_revisions"),
        sa.ForeignKeyConstraint(
            ["study_id"],
            ["studies.id"],
            name="fk_study_revisions_study_id_studies",
            ondelete="CASCADE",
        ),
        sa.ForeignKeyConstraint(
            ["comparison_id"],
            ["comparisons.id"],
            name="fk_study_revisions_comparison_id_comparisons",
        ),
        sa.UniqueConstraint("study_id", "n", name="uq_study_revisions_study_id_n"),
    )


def downgrade() -> None:
    op.drop_table("study_revisions")
    op.drop_index("ix_studies_tenant_id_id", table_name="studies")
    op.drop_table("studies")
    op.drop_index("ix_comparisons_job_id", table_name="comparisons")
    op.drop_index("ix_comparisons_measurement_id", table_name="comparisons")
    op.drop_index("ix_comparisons_tenant_id_id", table_name="comparisons")
    op.drop_table("comparisons")
    op.drop_table("measurement_channels")
    op.drop_index("ix_measurements_tenant_id_id", table_name="measurements")
    op.drop_table("measurements")
