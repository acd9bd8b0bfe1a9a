"""Measurement channels as binary blobs and back (little-endian float64, checksummed).

``encode`` gives one row of ``measurement_channels`` per channel; ``decode`` rebuilds the
``ChannelSet`` the comparison reads (the mean of the repeats is recomputed from them, so it is
the same as at upload). A channel whose blobs fail their checksum is refused.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable
from typing import Any

import numpy as np

from solver.validation.channelset import Channel, ChannelSet, make_channel

DTYPE = "<f8"


class CorruptMeasurement(RuntimeError):
    pass


def _bytes(values: Any) -> bytes:
    return np.ascontiguousarray(values, dtype=DTYPE).tobytes()


def _digest(*blobs: bytes) -> str:
    h = hashlib.sha256()
    for blob in blobs:
        h.update(len(blob).to_bytes(8, "little"))
        h.update(blob)
    return h.hexdigest()


def encode(measurement_id: str, channels: ChannelSet) -> list[dict[str, Any]]:
    """Rows of ``measurement_channels`` for every channel, in upload order."""
    rows = []
    for position, chan in enumerate(channels.channels.values()):
        time_data = _bytes(chan.time_s)
        values_data = _bytes(chan.values)
        repeats_data = b"".join(_bytes(r) for r in chan.repeats) if chan.repeats else b""
        rows.append(
            {
                "measurement_id": measurement_id,
                "position": position,
                "name": chan.name,
                "unit": chan.unit,
                "cfc": None if chan.cfc is None else float(chan.cfc),
                "sigma": None if chan.sigma is None else float(chan.sigma),
                "source": (chan.source or "")[:255],
                "dtype": DTYPE,
                "length": int(chan.time_s.size),
                "n_repeats": len(chan.repeats),
                "sha256": _digest(time_data, values_data, repeats_data),
                "time_data": time_data,
                "values_data": values_data,
                "repeats_data": repeats_data,
            }
        )
    return rows


def decode_channel(row: Any) -> Channel:
    time_data, values_data, repeats_data = (
        bytes(row.time_data),
        bytes(row.values_data),
        bytes(row.repeats_data),
    )
    if _digest(time_data, values_data, repeats_data) != row.sha256:
        raise CorruptMeasurement(f"measurement channel {row.name!r} fails its checksum")
    time_s = np.frombuffer(time_data, dtype=row.dtype).astype(np.float64)
    values = np.frombuffer(values_data, dtype=row.dtype).astype(np.float64)
    if time_s.size != row.length or values.size != row.length:
        raise CorruptMeasurement(f"measurement channel {row.name!r} has the wrong length")
    if row.n_repeats:
        stack = np.frombuffer(repeats_data, dtype=row.dtype).astype(np.float64)
        if stack.size != row.n_repeats * row.length:
            raise CorruptMeasurement(f"measurement channel {row.name!r} has broken repeats")
        curves = list(stack.reshape(row.n_repeats, row.length))
    else:
        curves = [values]
    return make_channel(
        row.name, row.unit, time_s, curves, cfc=row.cfc, sigma=row.sigma, source=row.source
    )


def decode(rows: Iterable[Any], *, source: str = "", format: str = "") -> ChannelSet:
    """The ChannelSet of a measurement's rows (ordered by ``position``)."""
    out = ChannelSet(source=source, format=format)
    for row in rows:
        out.channels[row.name] = decode_channel(row)
    return out
