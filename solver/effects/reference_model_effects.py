"""Reference-model effects: a tetrahedral mesh's locking, an elastic fluid's viscosity, a stiff
lung, a foam heart.

Each writes columns of the tissue material table (``kernels.tissue_materials``), as the tissue
effects do, so the tissue kernel runs unchanged. ``fluid_viscosity`` depends on each lung
element's size, so it gives the lung elements rows by size class (at most
``VISCOSITY_SIZE_CLASSES`` per lung row); ``reference_lung`` changes the sound speed that
viscosity scales with, so both recompute the lung's viscosity from what the model records in
``model.info`` and the result does not depend on the order the spec lists them in.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..assembly import ShotModel
from ..effect_declarations import reference_model as declared
from ..kernels import tissue_materials as tm
from .model_edits import rederive_row, tissue_rows

REFERENCE_LUNG_BULK_PA = 2.2e9  # soft tissue's bulk modulus, the low end of 2.2-2.6 GPa [L]
VISCOSITY_SIZE_CLASSES = 16  # log-spaced element-size classes of the lung's viscosity rows
_LUNG_STATE = "reference_lung_viscosity"  # model.info key: base viscosity, VC, row sizes


def locked_shear_modulus(shear_pa: float, bulk_pa: float, fraction: float) -> float:
    """Apparent shear modulus of a locking tetrahedral mesh, ``G' = G + alpha K``.

    Linear tetrahedra carry one volumetric constraint each and about five per node, more
    than the node's three free displacements, so a nearly incompressible layer resists shape
    change with a stiffness of the order of its bulk modulus [L: Hughes, The Finite Element
    Method (2000) 4.3; Bonet & Burton, Commun Numer Methods Eng 14 (1998) 437]. The linear
    form with a fraction alpha of K is [A].
    """
    return shear_pa + fraction * bulk_pa


def apply_volumetric_locking(model: ShotModel, params: dict[str, float]) -> None:
    """Raise the shear modulus of muscle and filling rows by ``alpha K`` (``locked_shear_modulus``).

    The hourglass modulus (``2 G + hg_bulk K``) and the stable step follow from the row, as
    for any shear modulus; E and nu are rederived.
    """
    if not model.has_tissue:
        return
    for layer, key in (("muscle", "muscle_shear_fraction"), ("filling", "filling_shear_fraction")):
        alpha = params[key]
        if alpha <= 0.0:
            continue
        for m in tissue_rows(model, (layer,), tm.ELASTIC):
            row = model.tmat_table[m]
            row[tm.C_G] = locked_shear_modulus(row[tm.C_G], row[tm.C_K], alpha)
            rederive_row(row)


def element_length(x0: np.ndarray, conn: np.ndarray) -> np.ndarray:
    """Characteristic length of each quadrilateral, ``A / max(|d13|, |d24|)``.

    LS-DYNA's length for 2D solids (area over the longest diagonal), the same the tissue
    kernel's stable step uses (``kernels.tissue``), on the mesh as built.
    """
    p = x0[conn]
    d13 = p[:, 0] - p[:, 2]
    d24 = p[:, 1] - p[:, 3]
    area = 0.5 * (d13[:, 0] * d24[:, 1] - d24[:, 0] * d13[:, 1])
    diag = np.sqrt(np.maximum((d13**2).sum(axis=1), (d24**2).sum(axis=1)))
    return np.abs(area) / diag


def elastic_fluid_viscosity(
    vc: float, length_m: float, sound_speed_m_s: float, rho: float
) -> float:
    """Tensor viscosity of LS-DYNA's elastic fluid, ``eta = VC dL a rho`` (Pa s).

    [L: LS-DYNA Keyword User's Manual, *MAT_ELASTIC_FLUID: the deviatoric stress is
    ``VC dL a rho`` times the deviatoric strain rate, VC 0.1-0.5.]
    """
    return vc * length_m * sound_speed_m_s * rho


def _lung_state(model: ShotModel) -> dict:
    """What the lung's viscosity is recomputed from: the base eta by row, VC, each row's size.

    Made on first use: each LUNG row's elements are split into log-spaced size classes, one
    row per class (the row's copy, its class's geometric mean length recorded).
    """
    state = model.info.get(_LUNG_STATE)
    if state is not None:
        return state
    lengths = element_length(model.tx0, model.tconn)
    table = [model.tmat_table]
    n_rows = model.tmat_table.shape[0]
    tmat = model.tmat.copy()
    row_length: dict[int, float] = {}
    row_base_eta: dict[int, float] = {}
    for m in tissue_rows(model, ("lung",), tm.LUNG):
        sel = model.tmat == m
        log_l = np.log(lengths[sel])
        lo, hi = float(log_l.min()), float(log_l.max())
        width = max(hi - lo, 1e-12) / VISCOSITY_SIZE_CLASSES
        level = np.minimum(((log_l - lo) / width).astype(np.int64), VISCOSITY_SIZE_CLASSES - 1)
        idx = np.flatnonzero(sel)
        first = True
        for lv in np.unique(level):
            in_class = idx[level == lv]
            mean_length = float(np.exp(np.log(lengths[in_class]).mean()))
            if first:  # the first class keeps the row itself
                row_length[m] = mean_length
                row_base_eta[m] = float(model.tmat_table[m, tm.C_ETA])
                first = False
                continue
            table.append(model.tmat_table[m][None, :].copy())
            tmat[in_class] = n_rows
            row_length[n_rows] = mean_length
            row_base_eta[n_rows] = float(model.tmat_table[m, tm.C_ETA])
            n_rows += 1
    model.tmat_table = np.ascontiguousarray(np.vstack(table))
    model.tmat = tmat
    state = {"vc": 0.0, "length": row_length, "base_eta": row_base_eta}
    model.info[_LUNG_STATE] = state
    return state


def _refresh_lung_viscosity(model: ShotModel) -> None:
    """``eta = eta_base + VC dL a rho`` on every lung row, a from the row's current K0 and rho."""
    state = model.info.get(_LUNG_STATE)
    if state is None or state["vc"] <= 0.0:
        return
    for m, length in state["length"].items():
        row = model.tmat_table[m]
        a = math.sqrt(row[tm.C_K] / row[tm.C_RHO0])
        row[tm.C_ETA] = state["base_eta"][m] + elastic_fluid_viscosity(
            state["vc"], length, a, row[tm.C_RHO0]
        )


def apply_fluid_viscosity(model: ShotModel, params: dict[str, float]) -> None:
    """The elastic fluid's tensor viscosity on the lung by element size (see
    ``elastic_fluid_viscosity``)."""
    vc = params["vc"]
    if vc <= 0.0 or not model.has_tissue or "lung" not in model.tissue_names:
        return
    _lung_state(model)["vc"] = vc
    _refresh_lung_viscosity(model)


def reference_bulk_modulus(k0_pa: float, fraction: float, k_ref_pa: float) -> float:
    """The lung's bulk modulus moved toward the reference's, ``K0' = K0^(1-f) K_ref^f``.

    A logarithmic interpolation [A] between the baseline lung (Rice 1983) and soft tissue's
    bulk modulus, the stiffness the reference's reported lung pressure implies (PHYSICS.md
    2.3.1); f = 0 is the baseline.
    """
    return math.exp((1.0 - fraction) * math.log(k0_pa) + fraction * math.log(k_ref_pa))


def apply_reference_lung(model: ShotModel, params: dict[str, float]) -> None:
    """Every lung row's K0 moved toward ``REFERENCE_LUNG_BULK_PA`` (``reference_bulk_modulus``)."""
    f = params["stiffness_fraction"]
    if f <= 0.0 or not model.has_tissue:
        return
    for m in tissue_rows(model, ("lung",), tm.LUNG):
        row = model.tmat_table[m]
        row[tm.C_K] = reference_bulk_modulus(row[tm.C_K], f, REFERENCE_LUNG_BULK_PA)
        rederive_row(row)
    _refresh_lung_viscosity(model)


def foam_shear_modulus(bulk_pa: float, poisson_ratio: float) -> float:
    """Shear modulus of an isotropic solid from K and nu, ``G = 3 K (1 - 2 nu) / (2 (1 + nu))``.

    [L: any elasticity text, e.g. Timoshenko & Goodier (1970) 1.6]; nu = 0 (LS-DYNA's
    low-density foam, *MAT_057) gives ``G = 3K/2``.
    """
    return 3.0 * bulk_pa * (1.0 - 2.0 * poisson_ratio) / (2.0 * (1.0 + poisson_ratio))


def apply_foam_heart(model: ShotModel, params: dict[str, float]) -> None:
    """The heart's Poisson ratio lowered toward a foam's zero, ``nu' = (1 - f) nu``.

    nu is the row's small-strain ratio of the loading curve's modulus (curve scale x K) and G;
    the new G follows from ``foam_shear_modulus`` at that modulus, the curve is unchanged.
    """
    f = params["foam_fraction"]
    if f <= 0.0 or not model.has_tissue:
        return
    for m in tissue_rows(model, ("heart",), tm.HEART):
        row = model.tmat_table[m]
        k = row[tm.C_K] * row[tm.C_CURVE_SCALE]
        g = row[tm.C_G]
        nu = (3.0 * k - 2.0 * g) / (2.0 * (3.0 * k + g))
        row[tm.C_G] = foam_shear_modulus(k, (1.0 - f) * nu)
        rederive_row(row)


VOLUMETRIC_LOCKING = replace(declared.VOLUMETRIC_LOCKING, apply=apply_volumetric_locking)
FLUID_VISCOSITY = replace(declared.FLUID_VISCOSITY, apply=apply_fluid_viscosity)
REFERENCE_LUNG = replace(declared.REFERENCE_LUNG, apply=apply_reference_lung)
FOAM_HEART = replace(declared.FOAM_HEART, apply=apply_foam_heart)

EFFECTS = (VOLUMETRIC_LOCKING, FLUID_VISCOSITY, REFERENCE_LUNG, FOAM_HEART)
