"""Each effect's equation against its closed form, and its edits of the built model."""

from __future__ import annotations

import math

import numpy as np
import pytest
from effect_cases import fast_spec

from solver.effects import catalog
from solver.effects.contact_effects import mismatch_gap_profile, pad_stiffness
from solver.effects.laminate_effects import delamination_map
from solver.effects.measurement_effects import first_order_lag, mount_transmissibility
from solver.effects.tissue_effects import (
    GAS_BULK_PA,
    cowper_symonds_constants,
    ring_overlap_fraction,
    wood_bulk_modulus,
)
from solver.kernels import plate as pk
from solver.kernels import timeloop as tl
from solver.kernels import tissue_materials as tm
from solver.model import build_shot, run_shot
from solver.spec import expand


def built():
    expanded = expand(fast_spec())
    return build_shot(expanded, expanded.shot_list()[0])


def test_wood_mixture_limits_and_one_percent_gas():
    k_t = 2.4e9
    assert wood_bulk_modulus(0.0, k_t) == pytest.approx(k_t, rel=1e-12)
    assert wood_bulk_modulus(1.0, k_t) == pytest.approx(GAS_BULK_PA, rel=1e-12)
    # 1 % gas: 1/K = 0.01/0.14186 MPa + 0.99/2400 MPa -> 14.1 MPa (hand value)
    assert wood_bulk_modulus(0.01, k_t) == pytest.approx(1.0 / (0.01 / GAS_BULK_PA + 0.99 / k_t))
    assert 13.9e6 < wood_bulk_modulus(0.01, k_t) < 14.3e6


def test_mismatch_gap_is_the_sagitta_difference():
    r = np.array([0.0, 0.025, 0.05])
    g = mismatch_gap_profile(r, 0.25, 0.4)
    exact = (0.25 - np.sqrt(0.25**2 - r**2)) - (0.4 - np.sqrt(0.4**2 - r**2))
    assert g[0] == 0.0
    # second order in r/R: the next terms, r^4/(8 R^3) per surface, are 2 % of the first
    # at r = 50 mm for these radii (hand value)
    assert np.allclose(g, exact, rtol=0.025)


def test_ring_overlap_fraction():
    r = np.array([0.01, 0.05, 0.2])
    assert np.array_equal(ring_overlap_fraction(r, 0.0, 0.03), [1.0, 0.0, 0.0])
    # a ring through the centre of a disc whose radius equals the offset: acos(1/2 r/d)/pi
    d = a = 0.04
    f = ring_overlap_fraction(np.array([0.04]), d, a)[0]
    assert f == pytest.approx(math.acos(0.5) / math.pi)
    assert ring_overlap_fraction(np.array([0.2]), 0.04, 0.03)[0] == 0.0


def test_cowper_symonds_increase_at_the_reference_rate():
    c, p = cowper_symonds_constants(2.0, 5.0)
    assert (1000.0 / c) ** (1.0 / p) == pytest.approx(2.0)


def test_delamination_map_is_loss_inside_and_one_outside():
    r = np.array([0.0, 0.05, 0.14])
    b = delamination_map(r, 0.75, 0.05)
    assert b[0] == pytest.approx(0.25, abs=1e-6)
    assert b[1] == pytest.approx(1.0 - 0.75 / 2.0)
    assert b[2] == pytest.approx(1.0, abs=1e-10)


def test_first_order_lag_step_response():
    dt, tau = 1e-6, 20e-6
    t = np.arange(400) * dt
    y = first_order_lag(np.ones_like(t), dt, tau)
    exact = 1.0 - np.exp(-(t + 0.5 * dt) / tau)  # the bilinear map centres the step at dt/2
    assert np.max(np.abs(y - exact)) < 2e-3


def test_mount_resonance_gain_and_dc():
    dt, period, zeta = 1e-6, 200e-6, 0.1
    t = np.arange(20000) * dt
    f_n = 1.0 / period
    y = mount_transmissibility(np.sin(2 * np.pi * f_n * t), dt, period, zeta)
    gain = np.max(np.abs(y[-2000:]))
    assert gain == pytest.approx(math.sqrt(1 + 4 * zeta**2) / (2 * zeta), rel=0.02)
    dc = mount_transmissibility(np.ones(8000), dt, period, zeta)
    assert dc[-1] == pytest.approx(1.0, abs=1e-6)  # transient exp(-zeta w t) < 1e-9 here


def test_trauma_pad_moves_the_laminate_and_softens_contact():
    base, model = built(), built()
    catalog()["trauma_pad"].apply(model, {"thickness_mm": 5.0, "modulus_mpa": 1.0})
    assert np.allclose(model.px0[:, 1], base.px0[:, 1] - 5e-3)
    assert np.allclose(model.gap0, base.gap0 - 5e-3)
    r = base.tx0[base.surf, 0]
    edges = np.concatenate([[0.0], 0.5 * (r[1:] + r[:-1]), [r[-1]]])
    k_pad = pad_stiffness(0.5 * (edges[1:] ** 2 - edges[:-1] ** 2), 1e6, 5e-3)
    assert np.allclose(1.0 / model.kc, 1.0 / base.kc + 1.0 / k_pad)


def test_edge_support_adds_kind_3_springs_on_the_edge_node():
    model = built()
    carrier = model.source.copy()  # the baseline's straps (kind 7) come first
    assert set(carrier[:, tl.SRC_KIND]) == {7.0}
    catalog()["edge_support"].apply(model, {"stiffness_mn_m2": 100.0, "damping_ratio": 0.1})
    assert np.array_equal(model.source[: len(carrier)], carrier)
    rows = model.source[len(carrier) :]
    assert rows.shape == (2, tl.N_SRC)
    assert set(rows[:, tl.SRC_KIND]) == {3.0}
    i = model.plate.n_nodes - 1
    assert set(rows[:, tl.SRC_INDEX]) == {float(i)}
    assert rows[0, tl.SRC_AMP] == pytest.approx(1e8 * model.plate.r0[i])


def test_delamination_lowers_s_bend_inside_its_zone():
    model = built()
    catalog()["laminate_delamination"].apply(model, {"loss": 0.5, "radius_mm": 40.0})
    seg = model.plate.seg_state
    inner = seg[:, pk.S_RM0] < 0.03
    outer = seg[:, pk.S_RM0] > 0.06
    assert np.allclose(seg[inner, pk.S_BEND], 0.5, atol=0.01)
    assert np.allclose(seg[outer, pk.S_BEND], 1.0, atol=1e-4)


def test_cavity_gaps_soften_and_lighten_the_filling_only():
    base, model = built(), built()
    catalog()["cavity_gaps"].apply(model, {"gas_fraction": 0.2})
    f = model.tissue_names.index("filling")
    m = model.tmat[model.elem_tissue == f][0]
    k_t = base.tmat_table[m, tm.C_K]
    assert model.tmat_table[m, tm.C_K] == pytest.approx(wood_bulk_modulus(0.2, k_t))
    assert model.tissue_mass.sum() < base.tissue_mass.sum()
    others = [i for i in range(base.tmat_table.shape[0]) if i != m]
    assert np.array_equal(model.tmat_table[others], base.tmat_table[others])


def test_compaction_needs_prior_hits_and_then_stiffens_the_hit_zone():
    eff = catalog()["compaction"]
    params = {"stiffening": 0.5, "permanent_set": 0.05, "radius_mm": 40.0}
    alone = built()
    eff.apply(alone, params)
    base = built()
    assert np.array_equal(alone.tmat_table, base.tmat_table)
    hit = built()
    hit.info["prior_hits"] = [{"offset_m": 0.0, "shot": 1}]
    eff.apply(hit, params)
    cen = hit.tx0[hit.tconn].mean(axis=1)
    muscle = hit.elem_tissue == hit.tissue_names.index("muscle")
    near = muscle & (cen[:, 0] < 0.03)
    far = muscle & (cen[:, 0] > 0.06)
    assert np.all(hit.tmat_table[hit.tmat[near], tm.C_STIFFENING] == 0.5)
    assert np.all(hit.tmat_table[hit.tmat[far], tm.C_STIFFENING] == 0.0)
    assert hit.tissue_mass.sum() > base.tissue_mass.sum()  # denser after the permanent set
    solver = expand(fast_spec()).solver
    bfd = run_shot(base, solver)["out"][:, 0]
    bfd_hit = run_shot(hit, solver)["out"][:, 0]
    assert np.max(np.abs(bfd_hit - bfd)) > 1e-3 * np.ptp(bfd)
