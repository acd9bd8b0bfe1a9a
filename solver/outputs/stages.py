"""The four load-transfer stages of the paper, as half-open time windows on our clock.

Source: Gui, Zhu et al., CMES 148(1) 2026 (stages I-IV on its FE clock: 0-16, 17-39, 39-80,
81-1600 us). PHYSICS.md section 0 moves them to our clock (t = 0 at first contact, 8 us after the
FE clock's zero) and makes them half-open: I [0, 8), II [8, 31), III [31, 72), IV [72, t_end).
"""

from __future__ import annotations

import math

import numpy as np

STAGE_NAMES: tuple[str, ...] = ("I", "II", "III", "IV")

# End None means "to the end of the run".
DEFAULT_STAGE_WINDOWS_US: dict[str, tuple[float, float | None]] = {
    "I": (0.0, 8.0),
    "II": (8.0, 31.0),
    "III": (31.0, 72.0),
    "IV": (72.0, None),
}


def stage_windows_us(
    t_end_us: float, user_windows_us: dict[str, tuple[float, float]] | None = None
) -> dict[str, tuple[float, float]]:
    """The stage windows ``{name: (start_us, end_us)}``, half-open ``[start, end)``.

    ``user_windows_us`` replaces the default window of each stage it names (it may also add
    stages of its own); an end of None or inf means ``t_end_us``. Given ends must exceed their
    starts (ValueError otherwise).
    """
    merged: dict[str, tuple[float, float | None]] = dict(DEFAULT_STAGE_WINDOWS_US)
    for name, window in (user_windows_us or {}).items():
        user_start, user_end = window
        merged[str(name)] = (float(user_start), None if user_end is None else float(user_end))
    out: dict[str, tuple[float, float]] = {}
    for name, (start, end) in merged.items():
        if not math.isfinite(start):
            raise ValueError(f"stage {name}: window start {start} us is not finite")
        if end is None or math.isinf(end):
            # open-ended: to the end of the run (empty when the run ends before it starts)
            out[name] = (start, max(float(t_end_us), start))
        elif end > start:
            out[name] = (start, end)
        else:
            raise ValueError(f"stage {name}: window [{start}, {end}) us is empty or invalid")
    return out


def stages_summary(windows_us: dict[str, tuple[float, float]]) -> dict[str, dict[str, float]]:
    """RESULT.md ``/stages``: ``{name: {"start_us", "end_us"}}`` (half-open, our clock)."""
    return {name: {"start_us": lo, "end_us": hi} for name, (lo, hi) in windows_us.items()}


def window_mask(t_us: np.ndarray, window_us: tuple[float, float]) -> np.ndarray:
    """Boolean mask of the samples inside the half-open window ``[start, end)``."""
    start, end = window_us
    return (t_us >= start) & (t_us < end)


def sample_times_us(t0_s: float, dt_s: float, n: int) -> np.ndarray:
    """Sample times in us, rounded to 1e-9 us so that window edges such as 72 us fall exactly."""
    return np.round((t0_s + dt_s * np.arange(n)) * 1e6, 9)
