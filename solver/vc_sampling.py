"""The node sets VClocal's D_local is read from, and the solver's sampling grid (PHYSICS.md 4).

D_local(t) = (area-weighted mean axial displacement of the muscle layer's outer surface nodes
with r <= R_set) - (the same over its inner surface), R_set = ``impact_site.
vc_region_radius_mm`` (0: the axis node pair). The paper averages "the response data of
multiple representative elements" on a 10 us grid [P: Gui, Zhu et al., CMES 148(1) 2026]; the
region and the grid are the reading's parameters [A]. The mean is the exact disc mean of the
surface displacement interpolated linearly between the surface's nodes (``surface_node_set``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .kernels import timeloop as tl
from .sensors import locate
from .site import SiteGeometry
from .spec import ExpandedSpec
from .state import Recorder, empty_recorder, new_recorder

ROW_TOLERANCE_M = 1e-9


def surface_node_set(x0: np.ndarray, z_m: float, region_radius_m: float):
    """The nodes of the mesh row nearest ``z_m`` that span r <= ``region_radius_m`` and their
    weights (summing to one); R = 0 gives the axis node alone.

    The weights are the exact disc mean of the displacement interpolated linearly between
    the row's nodes: on a segment [a, b], cut at c = min(b, R),
    ``int_a^c u r dr = u_a (b (c^2 - a^2)/2 - (c^3 - a^3)/3)/(b - a)
    + u_b ((c^3 - a^3)/3 - a (c^2 - a^2)/2)/(b - a)``, over ``R^2 / 2``.
    """
    row_z = x0[int(np.argmin(x0[:, 0] ** 2 + (x0[:, 1] - z_m) ** 2)), 1]
    row = np.flatnonzero(np.abs(x0[:, 1] - row_z) <= ROW_TOLERANCE_M)
    row = row[np.argsort(x0[row, 0])]
    r = x0[row, 0]
    if region_radius_m <= 0.0 or row.size == 1:
        return row[:1].astype(np.int64), np.ones(1)
    big_r = min(region_radius_m, float(r[-1]))
    n = int(np.searchsorted(r, big_r - ROW_TOLERANCE_M)) + 1  # nodes up to the one at or past R
    weights = np.zeros(n)
    for k in range(n - 1):
        lo, hi = r[k], r[k + 1]
        c = min(hi, big_r)
        if c <= lo:
            break
        sq, cu = 0.5 * (c * c - lo * lo), (c**3 - lo**3) / 3.0
        weights[k] += (hi * sq - cu) / (hi - lo)
        weights[k + 1] += (cu - lo * sq) / (hi - lo)
    return row[:n].astype(np.int64), weights / weights.sum()


def muscle_node_sets(geom: SiteGeometry, x0: np.ndarray, region_radius_m: float):
    """(outer, inner) node sets of the muscle layer at the impact point."""
    _, muscle = locate(geom, "muscle", 0.0)
    return [
        surface_node_set(x0, muscle.z_top_m, region_radius_m),
        surface_node_set(x0, muscle.z_bottom_m, region_radius_m),
    ]


def sampling_grid(
    reading: dict[str, Any], t_end_s: float, output_interval_s: float
) -> tuple[float, float, int]:
    """(interval, phase, rows) of the solver's D_local samples.

    Samples fall at ``phase + k sample_us``; with a CFC filter asked for, the filter acts on
    D_local before sampling, so the solver samples at the output interval from t = 0 and the
    outputs filter and then take the samples (``outputs.vc_local``).
    """
    if reading.get("filter_cfc") is not None:
        interval, phase = output_interval_s, 0.0
    else:
        interval, phase = reading["sample_us"] * 1e-6, reading["sample_phase_us"] * 1e-6
    rows = int(math.floor((t_end_s - phase) / interval + 1e-9)) + 1 if t_end_s >= phase else 0
    return interval, phase, rows


def vc_reading(expanded: ExpandedSpec) -> dict[str, Any]:
    """How D_local is read (RESULT.md ``/vc_local/reading``)."""
    site = expanded.impact_site
    return {
        "region_radius_mm": site.vc_region_radius_mm,
        "sample_us": site.vc_sample_us,
        "sample_phase_us": site.vc_sample_phase_us,
        "filter_cfc": site.vc_filter_cfc,
    }


def vc_sampler(model: Any, t_end_s: float, out_dt_s: float) -> Recorder:
    """The solver's D_local sampler: the outer and inner node sets' mean displacements."""
    if model.vc_reading is None or not model.vc_node_sets:
        return empty_recorder()
    interval, phase, rows = sampling_grid(model.vc_reading, t_end_s, out_dt_s)
    kinds = [tl.PR_NODESET_DISP_Z, tl.PR_NODESET_DISP_Z]
    return new_recorder(kinds, [0, 1], rows, interval, phase, model.vc_node_sets)
