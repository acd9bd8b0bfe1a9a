"""Tables: studies (one measurement, a base spec) and their revisions, each a comparison.

Revision 0 is the study's spec as given; revision n > 0 is that spec with the revision's
RFC 7386 merge patch and effects applied (``studies.service.revision_spec``), stored written
out in ``spec`` so that a revision never depends on how it was derived.
"""

from __future__ import annotations

from datetime import datetime
from typing import Any

import sqlalchemy as sa
from sqlalchemy.orm import Mapped, mapped_column

from ..db import Base, utcnow


class Study(Base):
    __tablename__ = "studies"
    __table_args__ = (sa.Index("ix_studies_tenant_id_id", "tenant_id", "id"),)

    id: Mapped[str] = mapped_column(sa.String(36), primary_key=True)
    tenant_id: Mapped[int] = mapped_column(sa.ForeignKey("tenants.id"))
    measurement_id: Mapped[str] = mapped_column(sa.ForeignKey("measurements.id"))
    name: Mapped[str | None] = mapped_column(sa.String(200), default=None)
    spec: Mapped[dict[str, Any]] = mapped_column(sa.JSON)
    options: Mapped[dict[str, Any]] = mapped_column(sa.JSON, default=dict)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)


class StudyRevision(Base):
    __tablename__ = "study_revisions"
    __table_args__ = (sa.UniqueConstraint("study_id", "n"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    study_id: Mapped[str] = mapped_column(sa.ForeignKey("studies.id", ondelete="CASCADE"))
    n: Mapped[int]
    effects: Mapped[list[Any]] = mapped_column(sa.JSON, default=list)
    spec_patch: Mapped[dict[str, Any] | None] = mapped_column(sa.JSON, default=None)
    spec: Mapped[dict[str, Any]] = mapped_column(sa.JSON)
    note: Mapped[str | None] = mapped_column(sa.Text, default=None)
    comparison_id: Mapped[str] = mapped_column(sa.ForeignKey("comparisons.id"))
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
