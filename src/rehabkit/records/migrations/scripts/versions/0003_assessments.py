"""A patient's simulated ankle model and the patient's assessments (range of motion, stiffness, spasticity).

Revision ID: 0003
Revises: 0002
Create Date: 2026-12-18
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0003"
down_revision = "0002"
branch_labels = None
depends_on = None


def upgrade() -> None:
    stamp = sa.DateTime(timezone=True)
    op.create_table(
        "patient_models",
        sa.Column("patient_id", sa.Integer(),
                  sa.ForeignKey("patients.id", ondelete="CASCADE", name="fk_patient_models_patient_id_patients"),
                  primary_key=True),
        sa.Column("patient_toml", sa.Text(), nullable=False),
        sa.Column("updated_at", stamp, nullable=False),
    )  # fmt: skip
    op.create_table(
        "assessments",
        sa.Column("id", sa.Integer(), primary_key=True),
        sa.Column("patient_id", sa.Integer(),
                  sa.ForeignKey("patients.id", ondelete="CASCADE", name="fk_assessments_patient_id_patients"),
                  nullable=False),
        sa.Column("number", sa.Integer(), nullable=False),
        sa.Column("performed_at", stamp, nullable=False),
        sa.Column("mode", sa.Integer(), nullable=False),
        sa.Column("plant", sa.String(32), nullable=False),
        sa.Column("simulated", sa.String(200), nullable=True),
        sa.Column("results", sa.JSON(), nullable=False),
        sa.UniqueConstraint("patient_id", "number", name="uq_assessments_patient_id"),
    )  # fmt: skip
    op.create_index("ix_assessments_patient_id", "assessments", ["patient_id"])


def downgrade() -> None:
    op.drop_table("assessments")
    op.drop_table("patient_models")
