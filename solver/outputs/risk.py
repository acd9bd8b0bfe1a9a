"""Injury-risk curves for the viscous criterion, read from ``solver/data/risk_curves.json``.

The default curve is the logistic ``P = 1/(1 + exp(a - b VC))`` through VCmax 1.0 m/s -> 25 % and
1.3 m/s -> 50 % risk of AIS 4+ (Lau & Viano 1986; Viano & Lau 1988), with a = 4.7607 and
b = 3.6620 s/m: derived from those two points, not a published fit (PHYSICS.md section 4). These
are whole-thorax criteria; the paper applied them to its local index VClocal and so do we, and
the result says so. Add a curve by adding an entry to the JSON file.
"""

from __future__ import annotations

import json
import math
from functools import lru_cache
from importlib import resources
from typing import Any

RISK_CURVES_FILE = "risk_curves.json"


@lru_cache(maxsize=1)
def _risk_table() -> dict[str, Any]:
    text = resources.files("solver").joinpath("data", RISK_CURVES_FILE).read_text("utf-8")
    return json.loads(text)


def risk_curves() -> dict[str, dict[str, Any]]:
    """All risk curves by name (copies)."""
    return {c["name"]: json.loads(json.dumps(c)) for c in _risk_table()["curves"]}


def default_risk_curve_name() -> str:
    """Name of the default curve."""
    return str(_risk_table()["default"])


DEFAULT_RISK_CURVE = default_risk_curve_name()


def risk_curve(name: str) -> dict[str, Any]:
    """The curve called ``name``; ValueError naming the known curves otherwise."""
    curves = risk_curves()
    if name not in curves:
        raise ValueError(f"unknown risk curve {name!r}; known: {', '.join(sorted(curves))}")
    return curves[name]


def risk_probability(curve: dict[str, Any], vc_m_s: float) -> float:
    """Probability (0-1) of the curve's injury at index value ``vc_m_s``.

    Kind "logistic": ``P = 1/(1 + exp(a - b VC))``.
    """
    if curve["kind"] == "logistic":
        a = float(curve["coefficients"]["a"])
        b = float(curve["coefficients"]["b"])
        z = a - b * float(vc_m_s)
        if z > 700.0:  # exp overflow; P is 0 to double precision
            return 0.0
        return 1.0 / (1.0 + math.exp(z))
    raise ValueError(f"risk curve {curve['name']!r}: unknown kind {curve['kind']!r}")


def risk_summary(vc_max_m_s: float | None, curve_name: str) -> dict[str, Any]:
    """RESULT.md ``/vc_local/risk``: ``p_ais4_plus``, ``curve`` and ``thresholds``.

    A threshold is ``exceeded`` when vc_max is strictly above it (None when vc_max is undefined).
    """
    curve = risk_curve(curve_name)
    p = None if vc_max_m_s is None else risk_probability(curve, vc_max_m_s)
    thresholds = [
        {
            "vc_m_s": float(th["vc_m_s"]),
            "risk_pct": float(th["risk_pct"]),
            "exceeded": None if vc_max_m_s is None else bool(vc_max_m_s > float(th["vc_m_s"])),
        }
        for th in curve.get("thresholds", [])
    ]
    return {
        "p_ais4_plus": p,
        "curve": {
            "name": curve["name"],
            "source": curve["source"],
            "formula": curve["formula"],
            "coefficients": dict(curve["coefficients"]),
            "note": curve["note"],
        },
        "thresholds": thresholds,
    }
