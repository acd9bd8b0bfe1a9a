"""Tables: measurements (tenant-scoped) and their channels as binary blobs.

One row per channel, like histories: time and values as little-endian float64 blobs, the
repeats (when there are several test curves) as one blob of ``n_repeats x n_samples``, and the
SHA-256 of the three blobs together; a channel whose checksum does not match is refused on read.
Values are SI; NaN marks a missing sample.
"""

from __future__ import annotations

from datetime import datetime
from typing import Any

import sqlalchemy as sa
from sqlalchemy.orm import Mapped, mapped_column

from ..db import Base, utcnow


class Measurement(Base):
    __tablename__ = "measurements"
    __table_args__ = (sa.Index("ix_measurements_tenant_id_id", "tenant_id", "id"),)

    id: Mapped[str] = mapped_column(sa.String(36), primary_key=True)
    tenant_id: Mapped[int] = mapped_column(sa.ForeignKey("tenants.id"))
    name: Mapped[str | None] = mapped_column(sa.String(200), default=None)
    format: Mapped[str] = mapped_column(sa.String(32))
    source_filename: Mapped[str | None] = mapped_column(sa.String(255), default=None)
    sha256: Mapped[str] = mapped_column(sa.String(64))
    n_channels: Mapped[int]
    n_scalars: Mapped[int] = mapped_column(default=0, server_default=sa.text("0"))
    mapping: Mapped[dict[str, Any] | None] = mapped_column(sa.JSON, default=None)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)


class MeasurementChannel(Base):
    __tablename__ = "measurement_channels"
    __table_args__ = (sa.UniqueConstraint("measurement_id", "name"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    measurement_id: Mapped[str] = mapped_column(
        sa.ForeignKey("measurements.id", ondelete="CASCADE")
    )
    position: Mapped[int]
    name: Mapped[str] = mapped_column(sa.String(80))
    unit: Mapped[str] = mapped_column(sa.String(16))
    cfc: Mapped[float | None] = mapped_column(default=None)
    sigma: Mapped[float | None] = mapped_column(default=None)
    source: Mapped[str] = mapped_column(sa.String(255), default="")
    dtype: Mapped[str] = mapped_column(sa.String(8))
    length: Mapped[int]
    n_repeats: Mapped[int]
    sha256: Mapped[str] = mapped_column(sa.String(64))
    time_data: Mapped[bytes] = mapped_column(sa.LargeBinary)
    values_data: Mapped[bytes] = mapped_column(sa.LargeBinary)
    repeats_data: Mapped[bytes] = mapped_column(sa.LargeBinary)


class MeasurementScalar(Base):
    """One scalar result: a result pointer, a channel statistic or an onset order (``kind``),
    its value in ``unit`` (None for an order), its standard deviation ``sigma`` in ``unit``, the
    set-up it belongs to, and for an order its events as a JSON list."""

    __tablename__ = "measurement_scalars"
    __table_args__ = (sa.UniqueConstraint("measurement_id", "name"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    measurement_id: Mapped[str] = mapped_column(
        sa.ForeignKey("measurements.id", ondelete="CASCADE")
    )
    position: Mapped[int]
    name: Mapped[str] = mapped_column(sa.String(80))
    kind: Mapped[str] = mapped_column(sa.String(16))
    setup: Mapped[str] = mapped_column(sa.String(32))
    pointer: Mapped[str | None] = mapped_column(sa.String(255), default=None)
    channel: Mapped[str | None] = mapped_column(sa.String(80), default=None)
    statistic: Mapped[str | None] = mapped_column(sa.String(16), default=None)
    value: Mapped[float | None] = mapped_column(default=None)
    unit: Mapped[str] = mapped_column(sa.String(16))
    sigma: Mapped[float]
    events: Mapped[list[Any] | None] = mapped_column(sa.JSON, default=None)
    source: Mapped[str] = mapped_column(sa.String(255), default="")
