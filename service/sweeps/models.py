"""Table: sweeps. The status is the sweep job's; each distinct design is one child job.

``designs`` holds one entry per design, ``{"inputs": {path: value}, "solve": k}``: design i is
answered by the k-th child of the sweep's job (children in id order, as they were spawned), so
designs with the same spec hash share one solve. ``solves`` holds per child its spec hash and
the outputs computed from its spec alone (``/armor``, ``/envelope``).
"""

from __future__ import annotations

from datetime import datetime
from typing import Any

import sqlalchemy as sa
from sqlalchemy.orm import Mapped, mapped_column

from ..db import Base, utcnow


class Sweep(Base):
    __tablename__ = "sweeps"
    __table_args__ = (sa.Index("ix_sweeps_tenant_id_id", "tenant_id", "id"),)

    id: Mapped[str] = mapped_column(sa.String(36), primary_key=True)
    tenant_id: Mapped[int] = mapped_column(sa.ForeignKey("tenants.id"))
    job_id: Mapped[str] = mapped_column(sa.ForeignKey("jobs.id"), index=True)
    name: Mapped[str | None] = mapped_column(sa.String(200), default=None)
    spec: Mapped[dict[str, Any]] = mapped_column(sa.JSON)
    axes: Mapped[list[Any]] = mapped_column(sa.JSON)
    design: Mapped[dict[str, Any]] = mapped_column(sa.JSON)
    effects: Mapped[list[Any]] = mapped_column(sa.JSON, default=list)
    outputs: Mapped[list[Any]] = mapped_column(sa.JSON)
    designs: Mapped[list[Any]] = mapped_column(sa.JSON)
    solves: Mapped[list[Any]] = mapped_column(sa.JSON)
    n_designs: Mapped[int]
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
