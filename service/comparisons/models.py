"""Table: comparisons. The status is the comparison job's; the report is that job's result.

``spec`` (a model to run, as a child simulation job) or ``model_job_id`` (an existing,
succeeded simulation) says which model run is compared; ``options`` keeps channels, windows,
diagnose and candidates as asked. The report (``solver.validation.compare``) is written as the
job's result summary by the worker's fenced completion, so a comparison and its report are
never out of step.
"""

from __future__ import annotations

from datetime import datetime
from typing import Any

import sqlalchemy as sa
from sqlalchemy.orm import Mapped, mapped_column

from ..db import Base, utcnow


class Comparison(Base):
    __tablename__ = "comparisons"
    __table_args__ = (sa.Index("ix_comparisons_tenant_id_id", "tenant_id", "id"),)

    id: Mapped[str] = mapped_column(sa.String(36), primary_key=True)
    tenant_id: Mapped[int] = mapped_column(sa.ForeignKey("tenants.id"))
    measurement_id: Mapped[str] = mapped_column(sa.ForeignKey("measurements.id"), index=True)
    job_id: Mapped[str] = mapped_column(sa.ForeignKey("jobs.id"), index=True)
    model_job_id: Mapped[str | None] = mapped_column(sa.ForeignKey("jobs.id"), default=None)
    spec: Mapped[dict[str, Any] | None] = mapped_column(sa.JSON, default=None)
    options: Mapped[dict[str, Any]] = mapped_column(sa.JSON, default=dict)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
