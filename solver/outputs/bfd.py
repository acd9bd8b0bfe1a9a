"""Back-face deformation (BFD) of the insert and, on the filling block, the filling's indentation.

BFD is the ``bfd`` history (m, positive into the body): its peak and time to peak (RESULT.md
``/bfd``). For the ``filling_block`` set-up the indentation is the peak of
``filling.surface.disp``, the depth of the filling's surface at the impact point (the paper's
Fig. 14: 58.52 mm FE, 60.08 mm test mean; Gui, Zhu et al., CMES 148(1) 2026).

NIJ Standard-0101.06 (2008) limits BFD into Roma Plastilina No. 1 clay to 44 mm. It is reported
only as labelled context: BFD into a thorax is not BFD into clay (PHYSICS.md section 4; Prather
et al. 1977; Hanlon & Gillich, Mil Med 2012).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .json_safe import finite_or_none

BFD_CHANNEL = "bfd"
FILLING_SURFACE_CHANNEL = "filling.surface.disp"
FILLING_BLOCK_SETUP = "filling_block"
NIJ_0101_06_CLAY_LIMIT_MM = 44.0

NIJ_CONTEXT = {
    "nij_0101_06_clay_bfd_limit_mm": NIJ_0101_06_CLAY_LIMIT_MM,
    "note": (
        "Context only: NIJ Standard-0101.06 limits back-face signature in Roma Plastilina No. 1 "
        "clay to 44 mm. It is a clay-backed acceptance limit and does not apply to BFD into a "
        "thorax or a filling block."
    ),
}


def peak_and_time(t_us: np.ndarray, y_m: np.ndarray | None) -> tuple[float | None, float | None]:
    """Peak of a displacement history in mm and its time in us (None, None if undefined)."""
    if y_m is None:
        return None, None
    y = np.asarray(y_m, dtype=float)
    if y.size == 0 or not np.all(np.isfinite(y)):
        return None, None
    i = int(np.argmax(y))
    return finite_or_none(1e3 * y[i]), finite_or_none(t_us[i])


BULGE_ONSET_M = 1.0e-3  # the back face's deflection on the axis that marks the bulge's onset


def first_crossing_us(t_us: np.ndarray, y_m: np.ndarray | None, level_m: float) -> float | None:
    """The first time (us) a history reaches ``level_m``, linearly interpolated between samples;
    None if it never does or the history is not finite."""
    if y_m is None:
        return None
    y = np.asarray(y_m, dtype=float)
    if y.size == 0 or not np.all(np.isfinite(y)):
        return None
    above = np.nonzero(y >= level_m)[0]
    if above.size == 0:
        return None
    k = int(above[0])
    if k == 0:
        return finite_or_none(t_us[0])
    w = (level_m - y[k - 1]) / (y[k] - y[k - 1])
    return finite_or_none(t_us[k - 1] + w * (t_us[k] - t_us[k - 1]))


def bfd_summary(t_us: np.ndarray, channels: dict[str, np.ndarray], *, site_preset: str) -> dict:
    """RESULT.md ``/bfd``: ``peak_mm``, ``time_to_peak_us``, ``bulge_onset_us`` (the first time
    the back face's deflection on the axis reaches 1 mm: the end of stage II in the paper's
    load path, PHYSICS.md 1), ``indentation_mm`` (filling block only, with
    ``indentation_time_us``) and the NIJ 44 mm figure as labelled ``context``."""
    bfd = channels.get(BFD_CHANNEL)
    peak_mm, t_peak_us = peak_and_time(t_us, bfd)
    out: dict[str, Any] = {
        "peak_mm": peak_mm,
        "time_to_peak_us": t_peak_us,
        "bulge_onset_us": first_crossing_us(t_us, bfd, BULGE_ONSET_M),
    }
    if site_preset == FILLING_BLOCK_SETUP:
        ind_mm, t_ind_us = peak_and_time(t_us, channels.get(FILLING_SURFACE_CHANNEL))
        out["indentation_mm"] = ind_mm
        out["indentation_time_us"] = t_ind_us
    out["context"] = dict(NIJ_CONTEXT)
    return out
