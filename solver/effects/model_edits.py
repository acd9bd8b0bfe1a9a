"""Data edits the built-in effects share: material rows, lumped masses, contact arrays.

Every edit keeps the built ``ShotModel`` self-consistent: a material row changed here gets its
derived columns (rho0, E, nu, mu_max_eff) recomputed exactly as ``material_row`` fills them; a
density change recomputes the lumped nodal masses and the contact dashpots that depend on them.
No kernel is touched (ARCHITECTURE.md "Effects and plugins").
"""

from __future__ import annotations

import numpy as np

from ..assembly import CONTACT_DAMPING_RATIO, ShotModel
from ..kernels import tissue_materials as tm
from ..tissue_mesh import lumped_masses

SOFT_TISSUES = ("muscle", "filling")  # the ELASTIC soft tissues of the thorax presets


def rederive_row(row: np.ndarray) -> None:
    """Refill the derived columns of a material row in place (as ``material_row`` does)."""
    k, g = row[tm.C_K], row[tm.C_G]
    row[tm.C_E] = 9.0 * k * g / (3.0 * k + g)
    row[tm.C_NU] = (3.0 * k - 2.0 * g) / (2.0 * (3.0 * k + g))
    eps_ps = row[tm.C_PERMANENT_SET]
    row[tm.C_RHO0] = row[tm.C_RHO] / (1.0 - eps_ps)
    if int(row[tm.C_MODEL]) in (tm.LUNG, tm.HEART):
        row[tm.C_MU_MAX_EFF] = (row[tm.C_MU_MAX] - eps_ps) / (1.0 - eps_ps)


def tissue_rows(model: ShotModel, names: tuple[str, ...], kind: int | None = None) -> list[int]:
    """Material-table rows used by elements of the named tissues (optionally of one model id)."""
    rows: set[int] = set()
    for name in names:
        if name not in model.tissue_names:
            continue
        t = model.tissue_names.index(name)
        rows.update(int(m) for m in np.unique(model.tmat[model.elem_tissue == t]))
    if kind is not None:
        rows = {m for m in rows if int(model.tmat_table[m, tm.C_MODEL]) == kind}
    return sorted(rows)


def refresh_masses(model: ShotModel) -> None:
    """Lumped masses from the current material densities; contact dashpots and step follow.

    The dashpot keeps the baseline's fraction of critical damping of each surface node,
    ``c = 2 zeta sqrt(k m)`` (``assembly.contact_arrays``); the contact step ``2 sqrt(m/k)``
    is recomputed with the new masses.
    """
    rho_e = tm.element_density(model.tmat, model.tmat_table)
    model.tissue_mass = lumped_masses(model.tx0, model.tconn, rho_e)
    refresh_contact(model)


def refresh_contact(model: ShotModel) -> None:
    """Contact dashpots and the contact stable step from the current ``kc`` and masses."""
    if model.surf.size == 0:
        return
    m = model.tissue_mass[model.surf]
    model.cc = 2.0 * CONTACT_DAMPING_RATIO * np.sqrt(model.kc * m)
    pos = model.kc > 0.0
    model.dt_contact = float(np.min(2.0 * np.sqrt(m[pos] / model.kc[pos]))) if pos.any() else 1.0e30


def surface_tributary_area(model: ShotModel) -> np.ndarray:
    """``int r dr`` (m^2 per radian) of each contact surface node, as ``contact_arrays`` uses."""
    r = model.tx0[model.surf, 0]
    edges = np.concatenate([[0.0], 0.5 * (r[1:] + r[:-1]), [r[-1]]])
    return 0.5 * (edges[1:] ** 2 - edges[:-1] ** 2)


def add_source_rows(model: ShotModel, rows: np.ndarray) -> None:
    """Append rows to the source table (``kernels.timeloop`` SRC_* columns)."""
    rows = np.atleast_2d(np.asarray(rows, dtype=np.float64))
    model.source = np.ascontiguousarray(np.vstack([model.source, rows]))
