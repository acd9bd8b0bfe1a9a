"""Tissue material laws, the material table and the mesh helpers.

Analytic checks: lung compaction equilibrium ``p = K0 mu/(1 - mu/mu_max)`` solved for mu;
Maxwell relaxation ``s(t) = 2 G1 gamma exp(-t/tau1)``; bone damage grows under overload.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from tissue_cases import TissueRun, column, push_surface

from solver.kernels.tissue_laws import material_update
from solver.kernels.tissue_materials import (
    BONE,
    C_DAMAGE_CRITICAL,
    C_K,
    C_MU_MAX_EFF,
    C_RHO0,
    ELASTIC,
    H_DAMAGE,
    H_EPS_P,
    H_V0,
    HEART,
    LUNG,
    N_HIST,
    element_density,
    material_row,
    material_table,
)
from solver.tissue_mesh import (
    axis_nodes,
    back_face_nodes,
    element_at,
    element_volumes,
    graded_edges,
    lumped_masses,
    structured_mesh,
    surface_nodes,
)


def test_material_row_validates_names_and_values():
    with pytest.raises(ValueError, match="unknown parameter"):
        material_row(ELASTIC, youngs=1.0)
    with pytest.raises(ValueError, match="unknown parameter"):
        material_row(BONE, mu_max=0.5)  # a lung parameter on bone
    with pytest.raises(ValueError):
        material_row(ELASTIC, G=-1.0)
    with pytest.raises(ValueError, match="tau"):
        material_row(ELASTIC, prony_g1=1e5)
    with pytest.raises(ValueError, match="Cowper"):
        material_row(ELASTIC, cs_c=10.0)
    with pytest.raises(ValueError):
        material_row(99)
    bone = material_row(BONE)
    assert bone[C_K] == pytest.approx(14.7e9 / (3.0 * 0.4))
    lung = material_row(LUNG, permanent_set=0.1)
    assert lung[C_RHO0] == pytest.approx(400.0 / 0.9)
    assert lung[C_MU_MAX_EFF] == pytest.approx((0.65 - 0.1) / 0.9)


def _one_element(row):
    mt = material_table([row])
    return mt, np.zeros((1, 4)), np.zeros((1, N_HIST))


def test_prony_branch_relaxes_exponentially():
    """A shear jump held constant: the Maxwell part decays as exp(-t/tau1)."""
    g1, tau = 2.0e5, 1.0e-4
    mt, stress, hist = _one_element(
        material_row(ELASTIC, G=1.0e4, prony_g1=g1, prony_tau1=tau, hg_bulk=0.001)
    )
    gamma_rate, dt_load = 1.0e3, 1.0e-7  # tensor shear rate, applied for one short step
    material_update(mt, 0, 0, 0.0, 0.0, 0.0, gamma_rate, 0.0, dt_load, 1.0, stress, hist)
    s0 = stress[0, 3]
    elastic = 2.0 * 1.0e4 * gamma_rate * dt_load
    dt = 2.0e-6
    for _ in range(50):
        material_update(mt, 0, 0, 0.0, 0.0, 0.0, 0.0, 0.0, dt, 1.0, stress, hist)
    expected = elastic + (s0 - elastic) * math.exp(-50 * dt / tau)
    assert stress[0, 3] == pytest.approx(expected, rel=1e-3)
    assert s0 == pytest.approx(2.0 * (1.0e4 + g1) * gamma_rate * dt_load, rel=2e-3)


def test_soft_tissue_cowper_symonds_stiffens_shear():
    """strain_rate_hardening slot: the elastic deviator is scaled by 1 + (rate/C)^(1/P)."""
    rate = 1.0e3
    plain = _one_element(material_row(ELASTIC))
    fast = _one_element(material_row(ELASTIC, cs_c=10.0, cs_p=2.0))
    for mt, stress, hist in (plain, fast):
        material_update(mt, 0, 0, 0.0, 0.0, 0.0, rate, 0.0, 1e-6, 1.0, stress, hist)
    eq_rate = math.sqrt(2.0 / 3.0 * 2.0 * rate**2)
    assert fast[1][0, 3] / plain[1][0, 3] == pytest.approx(1.0 + (eq_rate / 10.0) ** 0.5)


def test_heart_unloads_below_its_loading_curve():
    mt, stress, hist = _one_element(material_row(HEART))
    p_load, *_ = material_update(mt, 0, 0, 0, 0, 0, 0, 0, 1e-6, 0.8, stress, hist)  # mu 0.2
    material_update(mt, 0, 0, 0, 0, 0, 0, 0, 1e-6, 0.7, stress, hist)  # peak mu 0.3
    p_unload, *_ = material_update(mt, 0, 0, 0, 0, 0, 0, 0, 1e-6, 0.8, stress, hist)
    assert 0.0 < p_unload < 0.9 * p_load


def test_lung_compaction_column_reaches_the_eos_and_never_inverts():
    """2 MPa (3 K0) on a lung column: no inversion; static mu solves the EOS within 2 %."""
    row = material_row(LUNG)
    run = column([(0.02, row)], dz_m=1e-3)
    p0 = 2.0e6
    push_surface(run, p0)
    run.fixed[back_face_nodes(run.x0), 1] = True
    run.t_ramp = 2e-3
    run.alpha = 2.0e3
    run.start()
    min_j = 1.0
    while run.t < 6e-3:
        run.advance(2000)
        assert run.state["status"][0] == 0
        j = element_volumes(run.x, run.conn) / run.state["hist"][:, H_V0]
        min_j = min(min_j, j.min())
    k0, mu_max = row[C_K], row[C_MU_MAX_EFF]
    mu_expected = p0 / (k0 + p0 / mu_max)
    assert 1.0 - min_j < mu_max
    assert 1.0 - j.mean() == pytest.approx(mu_expected, rel=0.02)


def test_lung_block_under_a_punch_does_not_invert():
    """A 2D lung block pushed at 20 m/s over r < 10 mm for 0.6 ms (12 mm): status stays 0."""
    x0, conn = structured_mesh(graded_edges(0.05, 1e-3, 1.06), graded_edges(0.05, 1e-3, 1.06))
    run = TissueRun(
        x0, conn, np.zeros(conn.shape[0], np.int64), material_table([material_row(LUNG)])
    )
    top = surface_nodes(x0)
    punch = top[x0[top, 0] <= 0.01 + 1e-9]
    run.fixed[punch, :] = True
    run.v_presc[punch, 1] = 20.0
    run.fixed[back_face_nodes(x0), 1] = True
    run.start()
    while run.t < 6e-4:
        run.advance(1000)
        assert run.state["status"][0] == 0
    j = element_volumes(run.x, conn) / run.state["hist"][:, H_V0]
    assert j.min() > 0.0
    assert 1.0 - j.min() > 0.2  # it really compacted


def _bone_crush(v_push, n_chunks):
    row = material_row(BONE)
    run = column([(0.005, row)], dz_m=1e-3, q1=1.5, q2=0.06)
    top = surface_nodes(run.x0)
    run.fixed[top, 1] = True
    run.v_presc[top, 1] = v_push
    run.fixed[back_face_nodes(run.x0), 1] = True
    run.start()
    history = []
    for _ in range(n_chunks):
        run.advance(10)
        assert run.state["status"][0] == 0
        history.append(run.state["hist"][:, H_DAMAGE].mean())
    return row, run, np.asarray(history)


def test_bone_damage_grows_under_overload():
    """Uniaxial-strain crush of a bone column at 20 m/s (rate ~4000 /s, so the Cowper-Symonds
    factor is about 3.9): plastic strain and damage grow monotonically past yield, reach the
    critical damage, and a failed element carries no deviatoric stress."""
    row, run, history = _bone_crush(20.0, 12)
    hist = run.state["hist"]
    assert np.all(np.diff(history) >= 0.0)
    assert history[0] == 0.0 and history[-1] > 0.0
    assert hist[:, H_EPS_P].min() > 0.0
    failed = hist[:, H_DAMAGE] >= row[C_DAMAGE_CRITICAL] - 1e-12
    assert failed.any()
    assert np.all(run.state["elem_vm"][failed] == 0.0)
    assert np.all(run.state["elem_pressure"][failed] > 0.0)  # failed bone still takes pressure


def test_bone_stays_undamaged_below_yield():
    _row, run, history = _bone_crush(0.5, 12)  # peak equivalent stress ~10 MPa
    assert run.state["elem_vm"].max() < 0.5 * 101.4e6
    assert np.all(history == 0.0)
    assert np.all(run.state["hist"][:, H_EPS_P] == 0.0)


def test_mesh_helpers():
    x0, conn = structured_mesh([0.0, 1e-3, 3e-3], [0.0, 2e-3, 5e-3])
    assert conn.shape == (4, 4) and x0.shape == (9, 2)
    v = element_volumes(x0, conn)
    assert np.all(v > 0.0)
    assert v[1] == pytest.approx(2e-3 * 2e-3 * 2e-3)  # r_bar 2 mm, area 2 x 2 mm2
    rho = element_density(np.zeros(4, np.int64), material_table([material_row(ELASTIC)]))
    assert lumped_masses(x0, conn, rho).sum() == pytest.approx(1050.0 * v.sum())
    assert list(axis_nodes(x0)) == [0, 3, 6]
    assert list(surface_nodes(x0)) == [0, 1, 2]
    assert list(back_face_nodes(x0)) == [6, 7, 8]
    assert element_at(x0, conn, 2e-3, 4e-3) == 3
    with pytest.raises(ValueError):
        element_at(x0, conn, 4e-3, 1e-3)
