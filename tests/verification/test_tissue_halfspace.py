"""Axisymmetric elastic half-space under a uniform circular pressure (PHYSICS.md 5, item 7).

Sudden load: on the axis the P-wave from the loaded disc arrives at ``t = z / c_p``,
``c_p = sqrt((K + 4G/3)/rho)``; read as the half-amplitude crossing of the axial stress (the
plane-wave amplitude under the disc is the applied p until edge waves arrive). Slow load: the
static Boussinesq centre deflection of a uniformly loaded circle of radius a,
``w0 = 2 p a (1 - nu^2) / E`` [L: Timoshenko & Goodier, Theory of Elasticity, 3rd ed., 1970,
art. 138]. Hourglass energy must stay under 10 % of the internal energy in both.
"""

from __future__ import annotations

import numpy as np
import pytest
from tissue_cases import TissueRun, centroid_z, crossing_time, push_surface

from solver.kernels.ledger import HOURGLASS, INTERNAL
from solver.kernels.tissue_materials import ELASTIC, material_row, material_table
from solver.tissue_mesh import (
    back_face_nodes,
    element_at,
    graded_edges,
    outer_nodes,
    structured_mesh,
    surface_nodes,
)


@pytest.mark.parametrize(
    "params", [{}, {"rho": 1000.0, "K": 0.8e9, "G": 0.4e9}], ids=["muscle", "nu_0.29"]
)
def test_p_wave_arrival_on_axis(params):
    """Arrival at 30 mm depth on the axis within 1 % of z / c_p (0.5 mm elements, a = 15 mm).

    The half-amplitude point of a discrete front lags z/c by a dispersion delay that grows
    with the element size (about 0.6 dz without q, 0.3 dz with the default q for 1 mm
    elements), hence 0.5 mm elements at 30 mm depth.
    """
    row = material_row(ELASTIC, **params)
    x0, conn = structured_mesh(np.linspace(0.0, 0.04, 81), np.linspace(0.0, 0.04, 81))
    run = TissueRun(x0, conn, np.zeros(conn.shape[0], np.int64), material_table([row]))
    p0 = 1.0e5
    push_surface(run, p0, r_max_m=0.015)
    k, g, rho = row[3], row[4], row[2]
    c_p = np.sqrt((k + 4.0 * g / 3.0) / rho)
    e = element_at(x0, conn, 0.25e-3, 0.03025)
    run.start()
    out = run.advance(int(0.036 / c_p / run.next_dt), rec_elems=[e], stride=1)
    assert run.state["status"][0] == 0
    t_arr = crossing_time(out["t"], -out["szz"][:, 0], 0.5 * p0)
    assert t_arr == pytest.approx(centroid_z(run, e) / c_p, rel=0.01)
    assert run.ledger[HOURGLASS] < 0.10 * run.ledger[INTERNAL]


def test_static_boussinesq_centre_deflection():
    """Slow ramp + mass damping to rest: w0 within 3 % of 2 p a (1 - nu^2)/E.

    a = 10 mm, 2 mm elements under the load graded by 1.2 to a 400 mm (40 a) domain with
    rollers on the far faces; the truncation costs about a/(2R) ~ 1 % (a point-load tail
    ``w ~ p a^2 (1 - nu^2)/(E r)`` cut at R).
    """
    a, e_mod, nu, rho, size = 0.01, 1.0e6, 0.3, 1000.0, 0.4
    k, g = e_mod / (3.0 * (1.0 - 2.0 * nu)), e_mod / (2.0 * (1.0 + nu))
    h = 2e-3
    r_edges = np.concatenate([np.arange(0.0, a, h), a + graded_edges(size - a, h, 1.2)])
    x0, conn = structured_mesh(r_edges, graded_edges(size, h, 1.2))
    row = material_row(ELASTIC, rho=rho, K=k, G=g)
    omega1 = np.pi * np.sqrt(g / rho) / (2.0 * size)  # rough lowest mode
    period = 2.0 * np.pi / omega1
    run = TissueRun(
        x0, conn, np.zeros(conn.shape[0], np.int64), material_table([row]), q1=0.0, q2=0.0,
        alpha=2.0 * omega1, t_ramp=period,
    )  # fmt: skip
    p0 = 1.0e3
    push_surface(run, p0, r_max_m=a)
    run.fixed[back_face_nodes(x0), 1] = True
    run.fixed[outer_nodes(x0), 0] = True
    run.start()
    while run.t < 2.2 * period:
        run.advance(2000)
    assert run.state["status"][0] == 0
    centre = surface_nodes(x0)[0]
    w0 = 2.0 * p0 * a * (1.0 - nu**2) / e_mod
    assert run.x[centre, 1] - x0[centre, 1] == pytest.approx(w0, rel=0.03)
    assert run.ledger[HOURGLASS] < 0.10 * run.ledger[INTERNAL]
