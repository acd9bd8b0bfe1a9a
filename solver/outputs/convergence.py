"""The mesh convergence check of a run against the same spec at half the element size.

PHYSICS.md 5.8: the BFD peak and the maximum compression within 2 %, VClocal,max within 3 %.
"""

from __future__ import annotations

import math
from typing import Any

# PHYSICS.md 5.8: relative change at half the element size that counts as converged
CONVERGENCE_TOLERANCES = {"bfd_peak": 0.02, "max_compression": 0.02, "vc_max": 0.03}
CONVERGENCE_POINTERS = {
    "bfd_peak": ("bfd", "peak_mm"),
    "max_compression": ("vc_local", "max_compression_mm"),
    "vc_max": ("vc_local", "vc_max_m_s"),
}


def convergence_report(
    coarse: dict[str, Any], fine: dict[str, Any], mesh_scale: float
) -> dict[str, Any]:
    """RESULT.md ``/convergence``: |coarse - fine| / |fine| of the BFD peak, the maximum
    compression and VClocal,max, each with its tolerance (PHYSICS.md 5.8), and ``converged``
    when every one that both runs have is within it (a quantity neither has is left out)."""
    out: dict[str, Any] = {"mesh_scale": mesh_scale, "mesh_scale_fine": 0.5 * mesh_scale}
    ok = True
    for name, (section, key) in CONVERGENCE_POINTERS.items():
        a = (coarse.get(section) or {}).get(key)
        b = (fine.get(section) or {}).get(key)
        if a is None or b is None:
            out[name] = None
            continue
        rel = abs(a - b) / abs(b) if b != 0.0 else (0.0 if a == 0.0 else math.inf)
        within = rel <= CONVERGENCE_TOLERANCES[name]
        out[name] = {"coarse": a, "fine": b, "relative_difference": rel,
                     "tolerance": CONVERGENCE_TOLERANCES[name], "within": within}  # fmt: skip
        ok = ok and within
    out["converged"] = ok
    return out
