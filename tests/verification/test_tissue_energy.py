"""Energy verification of the tissue mesh (PHYSICS.md section 5, item 4).

Ledger per radian: kinetic (whole steps) + internal + viscous + hourglass = initial kinetic +
external work. With Q1 = Q2 = 0 and elastic materials nothing dissipates, so the total must
stay put: drift under 0.5 % over 1e4 steps. With q on the balance must close within 1 %.
"""

from __future__ import annotations

import numpy as np
import pytest
from tissue_cases import TissueRun, push_surface

from solver.kernels.ledger import INTERNAL, VISCOUS
from solver.kernels.tissue_materials import ELASTIC, material_row, material_table
from solver.tissue_mesh import graded_edges, structured_mesh


def _blob_run(v0, q1, q2, row):
    """A 24 x 24 mm block (graded in r), free faces, a Gaussian velocity blob into +z."""
    x0, conn = structured_mesh(graded_edges(0.024, 0.8e-3, 1.04), np.linspace(0.0, 0.024, 25))
    mat = np.zeros(conn.shape[0], dtype=np.int64)
    run = TissueRun(x0, conn, mat, material_table([row]), q1=q1, q2=q2, hg_coef=0.1)
    d2 = x0[:, 0] ** 2 + (x0[:, 1] - 0.012) ** 2
    run.v[:, 1] = v0 * np.exp(-d2 / 0.004**2)
    run.v[:, 0] = 0.3 * v0 * np.exp(-d2 / 0.004**2) * np.sin(400.0 * x0[:, 0])
    return run


@pytest.mark.parametrize(
    "row",
    [material_row(ELASTIC), material_row(ELASTIC, rho=1200.0, K=1.0e9, G=0.3e9)],
    ids=["muscle", "compressible"],
)
def test_elastic_energy_drift_without_q(row):
    """Q1 = Q2 = 0: |E(t) - E0| / E0 < 0.5 % over 1e4 steps."""
    run = _blob_run(1.0, 0.0, 0.0, row)
    run.start()
    e0 = run.ke0
    worst = 0.0
    for _ in range(20):
        run.advance(500)
        worst = max(worst, abs(run.total_energy() / e0 - 1.0))
    assert run.state["status"][0] == 0
    assert run.ledger[VISCOUS] == 0.0
    assert run.ledger[INTERNAL] > 0.1 * e0  # the energy really went through the stresses
    assert worst < 0.005


def test_ledger_balances_with_q_on_blob():
    """Q1 = 1.5, Q2 = 0.06, a violent blob (50 m/s): the ledger closes within 1 %."""
    run = _blob_run(50.0, 1.5, 0.06, material_row(ELASTIC))
    run.start()
    worst = 0.0
    for _ in range(10):
        run.advance(500)
        worst = max(worst, abs(run.balance_error()))
    assert run.state["status"][0] == 0
    assert run.ledger[VISCOUS] > 0.01 * run.ke0  # q did real work
    assert worst < 0.01


def test_ledger_balances_with_q_on_pressure_load():
    """A suddenly applied 2 MPa patch on a block: external work = stored + dissipated, 1 %."""
    x0, conn = structured_mesh(graded_edges(0.03, 1e-3, 1.05), np.linspace(0.0, 0.03, 31))
    mat = np.zeros(conn.shape[0], dtype=np.int64)
    run = TissueRun(x0, conn, mat, material_table([material_row(ELASTIC)]), q1=1.5, q2=0.06)
    push_surface(run, 2.0e6, r_max_m=0.008)
    run.start()
    worst = 0.0
    for _ in range(8):
        run.advance(500)
        worst = max(worst, abs(run.balance_error()))
    assert run.state["status"][0] == 0
    assert run.ledger[VISCOUS] > 0.0
    assert worst < 0.01
