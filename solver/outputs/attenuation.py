"""Attenuation of the load across the rib cage (RESULT.md ``/attenuation``).

Definitions (RESULT.md; the paper's Section on rib-cage protection, Gui, Zhu et al., CMES 148(1)
2026: sternum posterior pressure 39.3 % of its front, right-lung and heart peak stresses 65.3 %
and 82.2 % below the rib cage's). "Peak" is the maximum over the whole history; pressure is
positive in compression and stress is von Mises, so the peaks of interest are maxima. A
numerator that never goes positive counts as 0 (no compression arrived); a denominator peak that
is not positive leaves the quantity undefined (None).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .json_safe import finite_or_none

# quantity -> (kind, numerator channel, denominator channel)
# kind "ratio": 100 * num/den; kind "attenuation": 100 * (1 - num/den).
ATTENUATION_QUANTITIES: dict[str, tuple[str, str, str]] = {
    "sternum_back_to_front_pressure_pct": (
        "ratio",
        "sternum.back.pressure",
        "sternum.front.pressure",
    ),
    "costal_cartilage_pressure_attenuation_pct": (
        "attenuation",
        "costal_cartilage.back.pressure",
        "costal_cartilage.front.pressure",
    ),
    "sternum_soft_tissue_back_to_front_pressure_pct": (
        "ratio",
        "sternum_soft.back.pressure",
        "sternum_soft.front.pressure",
    ),
    "costal_soft_tissue_back_to_front_pressure_pct": (
        "ratio",
        "costal_soft.back.pressure",
        "costal_soft.front.pressure",
    ),
    "right_lung_stress_attenuation_pct": ("attenuation", "right_lung.stress", "rib.stress"),
    "heart_stress_attenuation_pct": ("attenuation", "heart.stress", "rib.stress"),
}


def definition_text(quantity: str) -> str:
    """The formula of one attenuation quantity, in words."""
    kind, num, den = ATTENUATION_QUANTITIES[quantity]
    if kind == "ratio":
        return f"100 * max({num}) / max({den})"
    return f"100 * (1 - max({num}) / max({den}))"


def peak_ratio_pct(kind: str, numerator: np.ndarray, denominator: np.ndarray) -> float | None:
    """``100 num/den`` ("ratio") or ``100 (1 - num/den)`` ("attenuation") of the history peaks."""
    num = np.asarray(numerator, dtype=float)
    den = np.asarray(denominator, dtype=float)
    if num.size == 0 or den.size == 0:
        return None
    if not (np.all(np.isfinite(num)) and np.all(np.isfinite(den))):
        return None
    den_peak = float(np.max(den))
    if not den_peak > 0.0:
        return None
    ratio = max(float(np.max(num)), 0.0) / den_peak
    return finite_or_none(100.0 * ratio if kind == "ratio" else 100.0 * (1.0 - ratio))


def attenuation_summary(channels: dict[str, np.ndarray]) -> dict[str, Any] | None:
    """RESULT.md ``/attenuation``: the six percentages, plus their ``definitions``.

    None when no channel any of them needs is present (a set-up with no body); a quantity whose
    channels are missing is None.
    """
    needed = {ch for _, num, den in ATTENUATION_QUANTITIES.values() for ch in (num, den)}
    if not needed.intersection(channels):
        return None
    out: dict[str, Any] = {}
    for quantity, (kind, num, den) in ATTENUATION_QUANTITIES.items():
        if num in channels and den in channels:
            out[quantity] = peak_ratio_pct(kind, channels[num], channels[den])
        else:
            out[quantity] = None
    out["definitions"] = {q: definition_text(q) for q in ATTENUATION_QUANTITIES}
    return out
