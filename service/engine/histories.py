"""Time histories as binary blobs: one row per (result, shot, channel), little-endian float64.

Each row keeps dtype, length, t0, dt, unit and the SHA-256 of its bytes; a blob whose checksum
does not match is refused on read rather than served.
"""

from __future__ import annotations

import hashlib
import io
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from solver.outputs.json_safe import json_clean
from solver.result import Histories

DTYPE = "<f8"


class CorruptHistory(RuntimeError):
    pass


def encode(result_id: int, histories: Sequence[Histories]) -> list[dict[str, Any]]:
    """Rows of the histories table for every channel of every shot (shots numbered from 1)."""
    rows = []
    for shot, hist in enumerate(histories, start=1):
        for channel, values in hist.channels.items():
            data = np.ascontiguousarray(values, dtype=DTYPE).tobytes()
            rows.append(
                {
                    "result_id": result_id,
                    "shot": shot,
                    "channel": channel,
                    "dtype": DTYPE,
                    "length": len(data) // 8,
                    "t0_s": float(hist.t0_s),
                    "dt_s": float(hist.dt_s),
                    "unit": hist.units.get(channel, ""),
                    "sha256": hashlib.sha256(data).hexdigest(),
                    "data": data,
                }
            )
    return rows


def decode(rows: Iterable[Any]) -> Histories:
    """One shot's Histories from its rows (each with the columns of ``encode``)."""
    channels: dict[str, np.ndarray] = {}
    units: dict[str, str] = {}
    t0_s = dt_s = 0.0
    for row in rows:
        data = bytes(row.data)
        if hashlib.sha256(data).hexdigest() != row.sha256:
            raise CorruptHistory(f"history {row.channel!r} of shot {row.shot} fails its checksum")
        values = np.frombuffer(data, dtype=row.dtype)
        if len(values) != row.length:
            raise CorruptHistory(f"history {row.channel!r} has {len(values)} of {row.length}")
        channels[row.channel] = values.astype(np.float64)
        units[row.channel] = row.unit
        t0_s, dt_s = row.t0_s, row.dt_s
    return Histories(t0_s, dt_s, channels, units)


def to_json(hist: Histories) -> dict[str, Any]:
    """JSON of one shot: ``t0_s``, ``dt_s``, ``time_s`` and channels; missing samples are null."""
    return json_clean(hist.to_json())


def to_npz(hist: Histories) -> bytes:
    """NumPy ``.npz``: ``time_s`` plus one array per channel (named as the channel)."""
    buf = io.BytesIO()
    arrays: dict[str, Any] = {"time_s": hist.t_s, **hist.channels}
    np.savez(buf, **arrays)
    return buf.getvalue()


def to_csv(hist: Histories) -> str:
    """The measurement CSV of FORMATS.md (the solver's writer)."""
    from solver.validation.io.io_csv import histories_csv_text

    return histories_csv_text(hist)
