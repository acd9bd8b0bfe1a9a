"""The result of a run: summary numbers (RESULT.md pointers) plus uniformly sampled histories."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .channels import unit_of


@dataclass
class Histories:
    """Time histories of one shot on a uniform grid ``t_s = t0_s + k dt_s`` (SI units)."""

    t0_s: float
    dt_s: float
    channels: dict[str, np.ndarray]
    units: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in self.channels:
            self.units.setdefault(name, unit_of(name))

    @property
    def n(self) -> int:
        return len(next(iter(self.channels.values()))) if self.channels else 0

    @property
    def t_s(self) -> np.ndarray:
        return self.t0_s + self.dt_s * np.arange(self.n)

    def select(self, names: list[str] | None) -> Histories:
        """A copy holding only ``names`` (all when None); unknown names raise KeyError."""
        if names is None:
            return self
        missing = [n for n in names if n not in self.channels]
        if missing:
            raise KeyError(", ".join(missing))
        return Histories(
            self.t0_s,
            self.dt_s,
            {n: self.channels[n] for n in names},
            {n: self.units[n] for n in names},
        )

    def to_json(self) -> dict[str, Any]:
        return {
            "t0_s": self.t0_s,
            "dt_s": self.dt_s,
            "time_s": self.t_s.tolist(),
            "channels": {
                name: {"unit": self.units[name], "values": values.tolist()}
                for name, values in self.channels.items()
            },
        }


@dataclass
class Result:
    """What ``solver.simulate`` returns.

    ``summary`` is the JSON object of RESULT.md (for a sequence: the first shot's summary at the
    top level, plus ``shots`` and ``group``); ``histories[k]`` are shot k+1's histories.
    """

    summary: dict[str, Any]
    histories: list[Histories]

    def to_json(self) -> dict[str, Any]:
        return self.summary
