"""Effects on the body's materials: cavity gaps, Prony relaxation, rate hardening, compaction.

Each writes the reserved columns of the tissue material table (``kernels.tissue_materials``)
or the baseline columns of a tissue's row, so the tissue kernel runs unchanged. Where a
density changes, the lumped masses follow (``model_edits.refresh_masses``).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..assembly import ShotModel
from ..effect_declarations import tissue as declared
from ..kernels import tissue_materials as tm
from .model_edits import (
    SOFT_TISSUES,
    rederive_row,
    refresh_masses,
    tissue_rows,
)

GAS_BULK_PA = 1.4 * 101325.0  # adiabatic air at 1 atm, gamma p0 [L]
GAS_DENSITY = 1.2  # kg/m3, air [L]
REFERENCE_RATE = 1000.0  # 1/s, the rate at which strain_rate_hardening's increase is stated


def wood_bulk_modulus(phi: float, k_tissue: float, k_gas: float = GAS_BULK_PA) -> float:
    """Bulk modulus of a tissue-gas mixture, ``1/K = phi/K_g + (1 - phi)/K_t``.

    Wood's equation for a bubbly liquid [L: Wood, A Textbook of Sound (1930); Brennen,
    Cavitation and Bubble Dynamics (1995) 1.13]: gas volume fraction phi; equal pressure in
    both phases.
    """
    return 1.0 / (phi / k_gas + (1.0 - phi) / k_tissue)


def apply_cavity_gaps(model: ShotModel, params: dict[str, float]) -> None:
    """The filling becomes a tissue-gas mixture of gas fraction phi (the unfilled thorax).

    ``K = Wood(phi)``, ``rho = (1 - phi) rho_t + phi rho_gas``, ``G = (1 - phi) G_t`` [A: the
    shear of the solid phase scales with its fraction]; the hourglass bulk fraction rises
    from the filling's 0.001 toward the lung's 1.0 as ``0.001 + phi (1 - 0.001)`` so a shear-
    poor mixture still resists hourglass modes (as the lung row does, ``tissue_materials``).
    """
    phi = params["gas_fraction"]
    if phi <= 0.0 or not model.has_tissue:
        return
    rows = tissue_rows(model, ("filling",), tm.ELASTIC)
    for m in rows:
        row = model.tmat_table[m]
        row[tm.C_K] = wood_bulk_modulus(phi, row[tm.C_K])
        row[tm.C_G] *= 1.0 - phi
        row[tm.C_RHO] = (1.0 - phi) * row[tm.C_RHO] + phi * GAS_DENSITY
        row[tm.C_HG_BULK] += phi * (1.0 - row[tm.C_HG_BULK])
        rederive_row(row)
    if rows:
        refresh_masses(model)


def apply_tissue_viscoelasticity(model: ShotModel, params: dict[str, float]) -> None:
    """One Prony shear term on muscle and filling: ``G(t) = G + G1 exp(-t/tau1)``.

    Written into the reserved columns ``prony_g1, prony_tau1`` of their rows; the tissue law
    integrates the Maxwell branch exactly per step (``tissue_laws._maxwell``, Simo & Hughes
    1998, 10.3). G stays the long-term modulus of the baseline.
    """
    g1 = params["g1_mpa"] * 1e6
    if g1 <= 0.0 or not model.has_tissue:
        return
    for m in tissue_rows(model, SOFT_TISSUES, tm.ELASTIC):
        model.tmat_table[m, tm.C_PRONY_G1] = g1
        model.tmat_table[m, tm.C_PRONY_TAU1] = params["tau1_us"] * 1e-6


def cowper_symonds_constants(increase: float, exponent: float) -> tuple[float, float]:
    """``(C, P)`` with ``(eps_dot_ref / C)^(1/P) = increase`` at eps_dot_ref = 1000/s.

    Cowper-Symonds factor ``1 + (eps_dot/C)^(1/P)`` [L: Cowper & Symonds, Brown Univ. TR 28
    (1957)], stated by its increase at a reference rate so that 0 is off and the map is
    continuous: ``C = eps_dot_ref / increase^P``.
    """
    return REFERENCE_RATE / increase**exponent, exponent


def apply_strain_rate_hardening(model: ShotModel, params: dict[str, float]) -> None:
    """Cowper-Symonds rate factor on the soft tissue's deviatoric stress (muscle, filling).

    The tissue law scales the elastic deviatoric stress by ``1 + (eps_dot/C)^(1/P)``
    (``tissue_materials``, columns cs_c, cs_p). The laminate is not included: its kernel has no
    rate-law slot (docs/SOLVER.md, known limits); a static stiffening would duplicate its
    calibration parameters.
    """
    a = params["increase_at_1000_per_s"]
    if a <= 0.0 or not model.has_tissue:
        return
    c, p = cowper_symonds_constants(a, params["exponent_p"])
    for m in tissue_rows(model, SOFT_TISSUES, tm.ELASTIC):
        model.tmat_table[m, tm.C_CS_C] = c
        model.tmat_table[m, tm.C_CS_P] = p


COMPACTION_TISSUES = ("muscle", "filling", "lung", "heart")
COMPACTION_LEVELS = 10  # the overlap fraction is rounded to tenths: at most 10 new rows a tissue


def ring_overlap_fraction(r: np.ndarray, offset: float, radius: float) -> np.ndarray:
    """Fraction of the circle of radius r (about this shot's axis) inside a disc of radius a
    centred at distance d: ``acos((r^2 + d^2 - a^2)/(2 r d))/pi`` (1 inside, 0 outside)
    [L: plane geometry]; an earlier impact at the axis (d = 0) covers r < a entirely."""
    r = np.asarray(r, dtype=float)
    if offset <= 0.0:
        return (r < radius).astype(float)
    with np.errstate(divide="ignore", invalid="ignore"):
        c = (r**2 + offset**2 - radius**2) / (2.0 * np.maximum(r, 1e-12) * offset)
    return np.arccos(np.clip(c, -1.0, 1.0)) / np.pi


def apply_compaction(model: ShotModel, params: dict[str, float]) -> None:
    """Stiffening and permanent set of soft tissue compacted by earlier hits.

    ``model.info["prior_hits"]`` (filled by the multi-hit driver): ``[{"offset_m", "shot"}]``.
    Each earlier impact compacted a disc of radius a around its point [A]; in this shot's
    axisymmetric model an element at radius r takes the fraction f of its ring inside those
    discs (``ring_overlap_fraction``, summed over hits, capped at 1) and gets
    ``stiffening = f s_c``, ``permanent_set = f eps_ps`` (the reserved columns of
    ``tissue_materials``: moduli x (1 + s_c), rho0 = rho/(1 - eps_ps), less void in lung and
    heart). f is rounded to tenths, so at most ten new rows per tissue. No hits: nothing.
    """
    hits = model.info.get("prior_hits", [])
    s_c, eps = params["stiffening"], params["permanent_set"]
    if not hits or not model.has_tissue or (s_c <= 0.0 and eps <= 0.0):
        return
    radius = params["radius_mm"] * 1e-3
    cen = model.tx0[model.tconn].mean(axis=1)
    frac = np.zeros(model.tconn.shape[0])
    for hit in hits:
        frac += ring_overlap_fraction(cen[:, 0], float(hit["offset_m"]), radius)
    level = np.rint(np.clip(frac, 0.0, 1.0) * COMPACTION_LEVELS).astype(np.int64)
    table = [model.tmat_table]
    n_rows = model.tmat_table.shape[0]
    tmat = model.tmat.copy()
    for name in COMPACTION_TISSUES:
        if name not in model.tissue_names:
            continue
        in_tissue = model.elem_tissue == model.tissue_names.index(name)
        for m in np.unique(model.tmat[in_tissue]):
            for lv in range(1, COMPACTION_LEVELS + 1):
                sel = in_tissue & (model.tmat == m) & (level == lv)
                if not sel.any():
                    continue
                f = lv / COMPACTION_LEVELS
                row = model.tmat_table[m].copy()
                row[tm.C_STIFFENING] += f * s_c
                row[tm.C_PERMANENT_SET] += f * eps
                rederive_row(row)
                table.append(row[None, :])
                tmat[sel] = n_rows
                n_rows += 1
    model.tmat_table = np.ascontiguousarray(np.vstack(table))
    model.tmat = tmat
    refresh_masses(model)
    # the compacted layer's permanent set recesses the body's surface under the earlier hits:
    # a local gap between insert and chest (the paper's "contact paths" change) [A]; its depth
    # is the volumetric set times the top layer's thickness (the muscle layer, D0)
    if len(model.surf) and model.geometry is not None and eps > 0.0:
        top = model.geometry.bands[0].layers[0]
        thickness = top.z_bottom_m - top.z_top_m
        r_s = model.tx0[model.surf, 0]
        f_s = np.zeros_like(r_s)
        for hit in hits:
            f_s += ring_overlap_fraction(r_s, float(hit["offset_m"]), radius)
        model.gap0[:] += np.clip(f_s, 0.0, 1.0) * eps * thickness


CAVITY_GAPS = replace(declared.CAVITY_GAPS, apply=apply_cavity_gaps)

TISSUE_VISCOELASTICITY = replace(
    declared.TISSUE_VISCOELASTICITY, apply=apply_tissue_viscoelasticity
)

STRAIN_RATE_HARDENING = replace(declared.STRAIN_RATE_HARDENING, apply=apply_strain_rate_hardening)

COMPACTION = replace(declared.COMPACTION, apply=apply_compaction)

EFFECTS = (CAVITY_GAPS, TISSUE_VISCOELASTICITY, STRAIN_RATE_HARDENING, COMPACTION)
