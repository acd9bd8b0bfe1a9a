"""The reference-model effects' equations against their closed forms, and their edits of the
built model: which rows change, by how much, and independence of the order they are listed in."""

from __future__ import annotations

import math

import numpy as np
import pytest
from effect_cases import fast_spec

from solver.effects import catalog
from solver.effects.reference_model_effects import (
    REFERENCE_LUNG_BULK_PA,
    VISCOSITY_SIZE_CLASSES,
    elastic_fluid_viscosity,
    element_length,
    foam_shear_modulus,
    locked_shear_modulus,
    reference_bulk_modulus,
)
from solver.kernels import tissue_materials as tm
from solver.model import build_shot
from solver.spec import expand


def built():
    expanded = expand(fast_spec())
    return build_shot(expanded, expanded.shot_list()[0])


def rows_of(model, tissue: str) -> np.ndarray:
    return np.unique(model.tmat[model.elem_tissue == model.tissue_names.index(tissue)])


def test_reference_model_effects_are_their_own_kind():
    kinds = {name: e.kind for name, e in catalog().items()}
    for name in ("volumetric_locking", "fluid_viscosity", "reference_lung", "foam_heart"):
        assert kinds[name] == "reference_model"
    assert kinds["tissue_viscoelasticity"] == "physical"


def test_closed_forms():
    assert locked_shear_modulus(1e6, 2.4e9, 0.25) == pytest.approx(1e6 + 0.6e9)
    # a 3 mm x 4 mm rectangle: area 12 mm2 over its 5 mm diagonal
    x0 = np.array([[0.0, 0.0], [3e-3, 0.0], [3e-3, 4e-3], [0.0, 4e-3]])
    assert element_length(x0, np.array([[0, 1, 2, 3]]))[0] == pytest.approx(2.4e-3)
    assert elastic_fluid_viscosity(0.2, 2e-3, 40.0, 400.0) == pytest.approx(6.4)
    k0 = 0.64e6
    assert reference_bulk_modulus(k0, 0.0, REFERENCE_LUNG_BULK_PA) == pytest.approx(k0)
    assert reference_bulk_modulus(k0, 1.0, REFERENCE_LUNG_BULK_PA) == pytest.approx(2.2e9)
    half = reference_bulk_modulus(k0, 0.5, REFERENCE_LUNG_BULK_PA)
    assert half == pytest.approx(math.sqrt(k0 * 2.2e9))
    assert foam_shear_modulus(5e6, 0.0) == pytest.approx(7.5e6)
    # round trip: nu from (K, G) and back
    k, g = 5e6, 0.8e6
    nu = (3 * k - 2 * g) / (2 * (3 * k + g))
    assert foam_shear_modulus(k, nu) == pytest.approx(g)


def test_volumetric_locking_stiffens_only_the_named_layers():
    base, model = built(), built()
    catalog()["volumetric_locking"].apply(
        model, {"muscle_shear_fraction": 0.2, "filling_shear_fraction": 0.0}
    )
    muscle = rows_of(model, "muscle")
    for m in muscle:
        g0, k = base.tmat_table[m, tm.C_G], base.tmat_table[m, tm.C_K]
        assert model.tmat_table[m, tm.C_G] == pytest.approx(g0 + 0.2 * k)
        e, nu = model.tmat_table[m, tm.C_E], model.tmat_table[m, tm.C_NU]
        assert e / (2 * (1 + nu)) == pytest.approx(model.tmat_table[m, tm.C_G])
    others = [i for i in range(base.tmat_table.shape[0]) if i not in set(muscle)]
    assert np.array_equal(model.tmat_table[others], base.tmat_table[others])


def test_fluid_viscosity_scales_with_each_lung_elements_size():
    base, model = built(), built()
    vc = 0.3
    catalog()["fluid_viscosity"].apply(model, {"vc": vc})
    lung = model.elem_tissue == model.tissue_names.index("lung")
    lengths = element_length(model.tx0, model.tconn)
    row = model.tmat_table[model.tmat]
    a = np.sqrt(row[:, tm.C_K] / row[:, tm.C_RHO0])
    exact = row[:, tm.C_RHO0] * a * vc * lengths
    added = row[:, tm.C_ETA] - base.tmat_table[base.tmat, tm.C_ETA]
    span = np.log(lengths[lung].max() / lengths[lung].min())
    # each class's length is within one class width of its elements' own (log scale)
    assert np.all(np.abs(np.log(added[lung] / exact[lung])) <= span / VISCOSITY_SIZE_CLASSES)
    assert np.array_equal(added[~lung], np.zeros((~lung).sum()))
    # no other material column moved, the element-to-tissue map is the same
    cols = [c for c in range(tm.N_COLS) if c != tm.C_ETA]
    assert np.array_equal(row[:, cols], base.tmat_table[base.tmat][:, cols])
    assert np.array_equal(model.tissue_mass, base.tissue_mass)


def test_reference_lung_and_fluid_viscosity_commute():
    params = {"fluid_viscosity": {"vc": 0.2}, "reference_lung": {"stiffness_fraction": 0.7}}
    tables = []
    for order in (("fluid_viscosity", "reference_lung"), ("reference_lung", "fluid_viscosity")):
        model = built()
        for name in order:
            catalog()[name].apply(model, params[name])
        tables.append(model.tmat_table[model.tmat])
    assert np.array_equal(tables[0], tables[1])
    k = tables[0][:, tm.C_K]
    base = built()
    lung = base.elem_tissue == base.tissue_names.index("lung")
    k0 = base.tmat_table[base.tmat[lung], tm.C_K]
    assert np.allclose(k[lung], reference_bulk_modulus(k0[0], 0.7, REFERENCE_LUNG_BULK_PA))


def test_foam_heart_reaches_zero_poisson_ratio():
    base, model = built(), built()
    catalog()["foam_heart"].apply(model, {"foam_fraction": 1.0})
    for m in rows_of(model, "heart"):
        k = base.tmat_table[m, tm.C_K] * base.tmat_table[m, tm.C_CURVE_SCALE]
        assert model.tmat_table[m, tm.C_G] == pytest.approx(1.5 * k)
        assert model.tmat_table[m, tm.C_K] == base.tmat_table[m, tm.C_K]  # the curve kept
