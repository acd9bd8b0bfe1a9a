"""Effects on the backing laminate: interlaminar delamination, elastic edge restraint.

``laminate_delamination`` lowers the per-segment bending multiplier ``S_BEND`` of the built
laminate (``kernels.plate``: ``D_e = f_b b_e D``) over the zone where the interlaminar shear is
high; ``edge_support`` adds linear springs with dashpots (source rows of kind 3,
``kernels.timeloop``) holding the laminate's edge node to its initial position.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..assembly import ShotModel
from ..effect_declarations import laminate as declared
from ..kernels import plate as pk
from ..kernels import timeloop as tl
from .model_edits import add_source_rows

DELAMINATION_TAPER_M = 2.5e-3  # width of the zone's edge, one laminate segment at scale 1 [A]


def delamination_map(r_mid: np.ndarray, loss: float, radius: float) -> np.ndarray:
    """Bending multiplier per segment: ``b(r) = 1 - loss / (1 + exp((r - R_d)/w))``.

    A laminate split into n sub-laminates that slide freely bends with ``D/n^2`` (each carries
    ``(h/n)^3``; n of them) [L: beam theory; delamination into sub-laminates in UHMWPE back
    faces: Hazzard et al., Compos A 115 (2018) 31], so ``loss = 1 - 1/n^2`` (0.75 for two,
    0.89 for three). The zone is where the transverse shear under the conoid's load exceeds
    the interlaminar strength: the shear resultant of a plate under a central load falls as
    ``Q = F/(2 pi r)`` outside the loaded patch, so that zone is a disc r < R_d [A: a static
    map; a progressive rule needs a kernel slot, docs/SOLVER.md, known limits]. The logistic
    edge of width w keeps the map continuous in R_d.
    """
    return 1.0 - loss / (1.0 + np.exp((r_mid - radius) / DELAMINATION_TAPER_M))


def apply_laminate_delamination(model: ShotModel, params: dict[str, float]) -> None:
    loss = params["loss"]
    if loss <= 0.0:
        return
    seg = model.plate.seg_state
    seg[:, pk.S_BEND] *= delamination_map(seg[:, pk.S_RM0], loss, params["radius_mm"] * 1e-3)


def edge_spring_rows(model: ShotModel, k_line: float, zeta: float) -> np.ndarray:
    """Source rows (kind 3) holding the edge node's r and w to their initial position.

    Stiffness per radian ``k = k_line R_edge`` (k_line per unit length of edge, so the
    restraint does not depend on the mesh); dashpot ``c = 2 zeta sqrt(k m_edge)``.
    """
    i = model.plate.n_nodes - 1
    r_edge = float(model.plate.r0[i])
    k = k_line * r_edge
    c = 2.0 * zeta * math.sqrt(k * float(model.plate.mass[i]))
    rows = np.zeros((2, tl.N_SRC))
    for row, comp in zip(rows, (0, 1), strict=True):
        row[tl.SRC_KIND] = 3.0
        row[tl.SRC_INDEX] = float(i)
        row[tl.SRC_COMP] = float(comp)
        row[tl.SRC_AMP] = k
        row[tl.SRC_T_ON] = 0.0
        row[tl.SRC_T_OFF] = 1.0e30
        row[tl.SRC_DAMP] = c
    return rows


def apply_edge_support(model: ShotModel, params: dict[str, float]) -> None:
    """Linear spring-dashpots on the laminate's edge node, radial and along the shot line.

    The carrier and straps hold the insert's rim [A]: a restraint of stiffness k_line per unit
    edge length in both in-plane (draw-in) and transverse directions. At the top of the range
    (1e9 N/m per m, over ten times the laminate's own radial membrane stiffness
    ``E_m h / R`` near 6e7 N/m per m) the edge is effectively held as in a frame; the
    rotation stays free (simply supported), as a spring on translations cannot hold it.
    """
    k_line = params["stiffness_mn_m2"] * 1e6
    if k_line <= 0.0:
        return
    add_source_rows(model, edge_spring_rows(model, k_line, params["damping_ratio"]))


LAMINATE_DELAMINATION = replace(declared.LAMINATE_DELAMINATION, apply=apply_laminate_delamination)

EDGE_SUPPORT = replace(declared.EDGE_SUPPORT, apply=apply_edge_support)

EFFECTS = (LAMINATE_DELAMINATION, EDGE_SUPPORT)
