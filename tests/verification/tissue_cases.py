"""Small builders shared by the tissue verification tests (tests only, not product code)."""

from __future__ import annotations

import numpy as np

from solver.kernels.tissue_materials import material_table
from solver.tissue_mesh import (
    element_centroids,
    segment_pressure_loads,
    structured_mesh,
    surface_nodes,
)
from solver.tissue_only import TissueRun


def column(layers, dz_m=1e-3, width_m=1e-3, q1=1.5, q2=0.06, hg_coef=0.1):
    """A uniaxial-strain column on the axis: every node has v_r = 0 (roller sides).

    ``layers`` is a list of (thickness_m, material_row) from the surface down.
    """
    z_edges = [0.0]
    mats = []
    for k, (thick, _row) in enumerate(layers):
        n = int(round(thick / dz_m))
        z_edges.extend(z_edges[-1] + dz_m * np.arange(1, n + 1))
        mats.extend([k] * n)
    x0, conn = structured_mesh(np.array([0.0, width_m]), np.asarray(z_edges))
    table = material_table([row for _t, row in layers])
    run = TissueRun(x0, conn, np.asarray(mats, dtype=np.int64), table, q1=q1, q2=q2,
                    hg_coef=hg_coef)  # fmt: skip
    run.fixed[:, 0] = True
    return run


def push_surface(run, pressure_pa, r_max_m=np.inf):
    """Uniform pressure on the z = 0 surface over r <= r_max_m (pushing into the body)."""
    top = surface_nodes(run.x0)
    r = run.x0[top, 0]
    p = np.where(0.5 * (r[1:] + r[:-1]) < r_max_m, pressure_pa, 0.0)
    run.f_unit[:] = segment_pressure_loads(run.x0, top, p)


def crossing_time(t, s, level):
    """First time the series s reaches level (linear interpolation between samples)."""
    k = int(np.argmax(s >= level))
    if k == 0 or s[k] < level:
        raise AssertionError("level never reached")
    return t[k - 1] + (level - s[k - 1]) / (s[k] - s[k - 1]) * (t[k] - t[k - 1])


def centroid_z(run, e):
    return float(element_centroids(run.x0, run.conn)[e, 1])
