"""The in-memory measurement: channels with SI unit, time, values, CFC class, noise and repeats.

Every reader (CSV, ISO-MME, LS-DYNA) builds a ``ChannelSet``; the comparison reads only this.
A channel with repeats keeps each repeat and compares with their mean; the spread (sample
standard deviation across repeats) is kept for plots and reports (VALIDATION.md section 1).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

MAX_UPLOAD_BYTES = 50 * 1024 * 1024
MAX_CHANNELS = 64
MAX_REPEATS = 32
MAX_SAMPLES = 5_000_000


@dataclass
class Channel:
    """One measured channel on its own time axis (SI units; NaN marks a missing sample).

    ``values`` is the mean of ``repeats`` when there are several, else the single curve;
    ``sigma`` is the noise standard deviation in SI units as recorded in the file (None when
    the file does not say; the comparison then estimates it and reports the estimate).
    """

    name: str
    unit: str
    time_s: np.ndarray
    values: np.ndarray
    cfc: float | None = None
    sigma: float | None = None
    repeats: list[np.ndarray] = field(default_factory=list)
    source: str = ""

    @property
    def n_repeats(self) -> int:
        return max(1, len(self.repeats))

    @property
    def spread(self) -> np.ndarray | None:
        """Sample standard deviation across repeats at each time (None for a single curve)."""
        if len(self.repeats) < 2:
            return None
        stack = np.vstack(self.repeats)
        with np.errstate(invalid="ignore"):
            counts = np.sum(np.isfinite(stack), axis=0)
            out = np.full(stack.shape[1], np.nan)
            ok = counts >= 2
            out[ok] = np.nanstd(stack[:, ok], axis=0, ddof=1)
        return out

    @property
    def valid(self) -> np.ndarray:
        return np.isfinite(self.values)

    def to_json(self) -> dict:
        return {
            "name": self.name,
            "unit": self.unit,
            "n_samples": int(self.time_s.size),
            "t_start_us": float(self.time_s[0] * 1e6),
            "t_end_us": float(self.time_s[-1] * 1e6),
            "cfc": self.cfc,
            "sigma": self.sigma,
            "repeats": self.n_repeats,
            "missing_samples": int(np.sum(~self.valid)),
            "source": self.source,
        }


def mean_of_repeats(curves: list[np.ndarray]) -> np.ndarray:
    """Mean across repeats on a common time axis, ignoring missing samples (NaN where all miss)."""
    if len(curves) == 1:
        return np.asarray(curves[0], dtype=float).copy()
    stack = np.vstack(curves)
    counts = np.sum(np.isfinite(stack), axis=0)
    sums = np.nansum(stack, axis=0)
    out = np.full(stack.shape[1], np.nan)
    ok = counts > 0
    out[ok] = sums[ok] / counts[ok]
    return out


def make_channel(
    name: str,
    unit: str,
    time_s: np.ndarray,
    curves: list[np.ndarray],
    *,
    cfc: float | None = None,
    sigma: float | None = None,
    source: str = "",
) -> Channel:
    """A channel from one or more curves sampled on ``time_s``."""
    curves = [np.asarray(c, dtype=float) for c in curves]
    return Channel(
        name=name,
        unit=unit,
        time_s=np.asarray(time_s, dtype=float),
        values=mean_of_repeats(curves),
        cfc=cfc,
        sigma=sigma,
        repeats=curves if len(curves) > 1 else [],
        source=source,
    )


@dataclass
class ChannelSet:
    """The channels of one measurement by our channel name (RESULT.md), and their source;
    ``scalars``: its scalar results (``scalars.Scalar``), beside or instead of channels."""

    channels: dict[str, Channel] = field(default_factory=dict)
    source: str = ""
    format: str = ""
    scalars: list[Any] = field(default_factory=list)

    def __getitem__(self, name: str) -> Channel:
        return self.channels[name]

    def __contains__(self, name: object) -> bool:
        return name in self.channels

    def __iter__(self) -> Iterator[str]:
        return iter(self.channels)

    def __len__(self) -> int:
        return len(self.channels)

    @property
    def names(self) -> list[str]:
        return list(self.channels)

    def to_json(self) -> dict:
        return {
            "source": self.source,
            "format": self.format,
            "channels": [c.to_json() for c in self.channels.values()],
            "scalars": [s.to_json() for s in self.scalars],
        }
