"""Verification of the tissue mesh on 1D waves (PHYSICS.md section 5, items 1-3).

Columns in uniaxial strain (all nodes v_r = 0, one element wide on the axis). The analytic
answers: P-wave speed ``c = sqrt((K + 4G/3)/rho)``; transmitted stress ``2 Z2/(Z1 + Z2)`` of
the incident one, ``Z = rho c``; symmetric impact of equal columns, particle velocity v/2 and
stress ``rho c v/2``.
"""

from __future__ import annotations

import numpy as np
import pytest
from tissue_cases import TissueRun, centroid_z, column, crossing_time, push_surface

from solver.kernels.tissue_materials import (
    BONE,
    C_RHO0,
    CARTILAGE,
    ELASTIC,
    LUNG,
    material_row,
    material_table,
    wave_modulus0,
)
from solver.tissue_mesh import element_at, structured_mesh

MUSCLE = material_row(ELASTIC)
SHEAR_STIFF = material_row(ELASTIC, rho=1500.0, K=1.0e9, G=0.5e9)


def p_wave_speed(row):
    return float(np.sqrt(wave_modulus0(row[None, :])[0] / row[C_RHO0]))


@pytest.mark.parametrize("row", [MUSCLE, SHEAR_STIFF], ids=["muscle", "shear_stiff"])
def test_column_wave_arrival_matches_p_wave_speed(row):
    """Half-amplitude arrival of a step at 80 mm within 1 % of z/c (default Q1, Q2)."""
    run = column([(0.1, row)])
    p0 = 1.0e5
    push_surface(run, p0)
    c = p_wave_speed(row)
    depths = (0.04, 0.08)
    elems = [element_at(run.x0, run.conn, 0.5e-3, d + 0.5e-3) for d in depths]
    run.start()
    out = run.advance(int(0.09 / c / run.next_dt), rec_elems=elems, stride=1)
    assert run.state["status"][0] == 0
    t_arr = [crossing_time(out["t"], -out["szz"][:, j], 0.5 * p0) for j in range(2)]
    z = [centroid_z(run, e) for e in elems]
    assert t_arr[1] == pytest.approx(z[1] / c, rel=0.01)
    # front speed between the two depths (no start-up offset)
    assert (z[1] - z[0]) / (t_arr[1] - t_arr[0]) == pytest.approx(c, rel=0.01)


BONE_ROW = material_row(BONE)
CARTILAGE_ROW = material_row(CARTILAGE)
LUNG_ROW = material_row(LUNG, eta=0.0)  # plateau only; the tensor viscosity acts on the front

# (name, material 1, thickness 1, dz 1, material 2, thickness 2, dz 2, front run in 2)
PAIRS = [
    ("muscle_bone", MUSCLE, 0.03, 1e-3, BONE_ROW, 0.06, 1e-3, 0.04),
    ("bone_muscle", BONE_ROW, 0.06, 1e-3, MUSCLE, 0.04, 1e-3, 0.03),
    ("muscle_cartilage", MUSCLE, 0.03, 1e-3, CARTILAGE_ROW, 0.012, 2e-4, 0.008),
    ("bone_lung", BONE_ROW, 0.10, 1e-3, LUNG_ROW, 0.002, 2e-5, 0.0012),
]


@pytest.mark.parametrize("case", PAIRS, ids=[p[0] for p in PAIRS])
def test_interface_transmitted_stress(case):
    """Transmitted stress plateau within 2 % of 2 Z2/(Z1 + Z2) times the incident step."""
    _name, row1, l1, dz1, row2, l2, dz2, run2 = case
    c1, c2 = p_wave_speed(row1), p_wave_speed(row2)
    assert run2 / c2 < 2.0 * l1 / c1  # read before the surface re-reflection arrives
    n1, n2 = round(l1 / dz1), round(l2 / dz2)
    z_edges = np.concatenate([dz1 * np.arange(n1 + 1), l1 + dz2 * np.arange(1, n2 + 1)])
    x0, conn = structured_mesh(np.array([0.0, 1e-3]), z_edges)
    mat = np.concatenate([np.zeros(n1), np.ones(n2)]).astype(np.int64)
    run = TissueRun(x0, conn, mat, material_table([row1, row2]))
    run.fixed[:, 0] = True
    p0 = 1.0e5
    push_surface(run, p0)
    run.start()
    t_end = l1 / c1 + run2 / c2
    while run.t < t_end:
        run.advance(max(1, min(1000, int((t_end - run.t) / run.next_dt))))
    assert run.state["status"][0] == 0
    zc = x0[conn, 1].mean(axis=1)
    plateau = (zc > l1 + 0.15 * run2) & (zc < l1 + 0.6 * run2)
    transmitted = -run.state["stress"][plateau, 1].mean()
    z1, z2 = row1[C_RHO0] * c1, row2[C_RHO0] * c2
    assert transmitted / p0 == pytest.approx(2.0 * z2 / (z1 + z2), rel=0.02)


def _symmetric_impact(v0, q1, q2, n=100, dz=1e-3):
    run = column([(2 * n * dz, MUSCLE)], dz_m=dz, q1=q1, q2=q2)
    half = n * dz
    z = run.x0[:, 1]
    run.v[:, 1] = np.where(z < half - 1e-9, v0, np.where(z < half + 1e-9, 0.5 * v0, 0.0))
    c = p_wave_speed(MUSCLE)
    run.start()
    run.advance(int(0.5 * half / c / run.next_dt))
    zc = run.x0[run.conn, 1].mean(axis=1)
    szz = -run.state["stress"][:, 1]
    plateau = np.abs(zc - half) < 0.3 * half
    front = np.abs(zc - half) < 0.7 * half
    nodes = np.abs(z - half) < 0.3 * half
    s_plateau = szz[plateau].mean()
    return {
        "stress": s_plateau / (MUSCLE[1] * c * 0.5 * v0),
        "velocity": run.v[nodes, 1].mean() / (0.5 * v0),
        "overshoot": szz[front].max() / s_plateau - 1.0,
        "ripple": np.abs(szz[plateau] / s_plateau - 1.0).max(),
        "status": run.state["status"][0],
    }


def test_symmetric_impact_velocity_and_stress():
    """Equal columns at 10 m/s: v/2 and rho c v/2 within 2 %; with Q1 = 1.5, Q2 = 0.06 the front
    overshoot stays under 10 % and the plateau ripple under 1 % (measured: 8.1 % and
    0.7 %); without q they are 24 % and 5.3 %, so q must at least halve the overshoot."""
    with_q = _symmetric_impact(10.0, 1.5, 0.06)
    no_q = _symmetric_impact(10.0, 0.0, 0.0)
    assert with_q["status"] == 0
    assert with_q["stress"] == pytest.approx(1.0, rel=0.02)
    assert with_q["velocity"] == pytest.approx(1.0, rel=0.02)
    assert with_q["overshoot"] < 0.10
    assert with_q["ripple"] < 0.01
    assert with_q["overshoot"] < 0.5 * no_q["overshoot"]
