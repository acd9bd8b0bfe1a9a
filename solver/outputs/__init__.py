"""Derived outputs of a run, computed from its time histories (RESULT.md summary fields).

``summarize`` gives ``bfd``, ``attenuation``, ``vc_local``, ``peaks``, ``stages`` and ``fits``;
``vc_local_history`` gives the ``vc_local`` channel. Energy and provenance are made elsewhere.
"""

from __future__ import annotations

from .paper_compare import compare_with_paper, load_paper_targets
from .risk import DEFAULT_RISK_CURVE, risk_curve, risk_curves, risk_probability
from .stages import DEFAULT_STAGE_WINDOWS_US, stage_windows_us
from .summary import summarize
from .vc_local import vc_local_history

__all__ = [
    "DEFAULT_RISK_CURVE",
    "DEFAULT_STAGE_WINDOWS_US",
    "compare_with_paper",
    "load_paper_targets",
    "risk_curve",
    "risk_curves",
    "risk_probability",
    "stage_windows_us",
    "summarize",
    "vc_local_history",
]
