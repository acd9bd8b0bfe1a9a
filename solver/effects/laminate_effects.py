"""Effects on the backing laminate: interlaminar delamination, elastic edge restraint.

``laminate_delamination`` lowers the per-segment bending multiplier ``S_BEND`` of the built
laminate (``kernels.plate``: ``D_e = f_b b_e D``) over the zone where the interlaminar shear is
high; ``edge_support`` adds linear springs with dashpots (source rows of kind 3,
``kernels.timeloop``) holding the laminate's edge node to its initial position.
"""

from __future__ import annotations

import math

import numpy as np

from ..assembly import ShotModel
from ..kernels import plate as pk
from ..kernels import timeloop as tl
from . import Effect, EffectParam
from .model_edits import BODY_CHANNELS, PLATE_CHANNELS, PROJECTILE_CHANNELS, add_source_rows

PHYSICAL_CHANNELS = PLATE_CHANNELS + PROJECTILE_CHANNELS + BODY_CHANNELS
# the edge acts after the rod has eroded: its length is untouched
EDGE_CHANNELS = PLATE_CHANNELS + ("projectile.velocity",) + BODY_CHANNELS
DELAMINATION_TAPER_M = 2.5e-3  # width of the zone's edge, one laminate segment at scale 1 [A]


def delamination_map(r_mid: np.ndarray, loss: float, radius: float) -> np.ndarray:
    """Bending multiplier per segment: ``b(r) = 1 - loss / (1 + exp((r - R_d)/w))``.

    A laminate split into n sub-laminates that slide freely bends with ``D/n^2`` (each carries
    ``(h/n)^3``; n of them) [L: beam theory; delamination into sub-laminates in UHMWPE back
    faces: Hazzard et al., Compos A 115 (2018) 31], so ``loss = 1 - 1/n^2`` (0.75 for two,
    0.89 for three). The zone is where the transverse shear under the conoid's load exceeds
    the interlaminar strength: the shear resultant of a plate under a central load falls as
    ``Q = F/(2 pi r)`` outside the loaded patch, so that zone is a disc r < R_d [A: a static
    map; a progressive rule needs a kernel slot, see docs/requests_effects.md]. The logistic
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


LAMINATE_DELAMINATION = Effect(
    name="laminate_delamination",
    summary="Extra interlaminar shear failure: the laminate splits into sub-laminates",
    mechanism=(
        "Where the interlaminar shear under the conoid exceeds the laminate's strength, plies "
        "separate and bend as independent sub-laminates; the bending stiffness there falls "
        "beyond the baseline's bending factor, so the bulge becomes narrower and deeper."
    ),
    params=(
        EffectParam(
            "loss",
            "1",
            0.0,
            0.0,
            0.9,
            "[L] n free sub-laminates bend with D/n^2: 0.75 for two, 0.89 for three",
        ),
        EffectParam(
            "radius_mm",
            "mm",
            50.0,
            10.0,
            140.0,
            "[A] delaminated zone radius; tens of mm around the impact in UHMWPE back faces "
            "(Hazzard et al. 2018), up to the insert's equal-area radius",
        ),
    ),
    channels=PHYSICAL_CHANNELS,
    source="Hazzard et al., Compos A 115 (2018) 31; kernels.plate (S_BEND)",
    equations="S_BEND_e *= 1 - loss / (1 + exp((r_e - R_d)/2.5 mm)); D_e = f_b S_BEND_e D",
    apply=apply_laminate_delamination,
)

EDGE_SUPPORT = Effect(
    name="edge_support",
    summary="An elastic restraint of the insert's edge by carrier and straps, up to held",
    mechanism=(
        "The rim of a body-mounted insert is held by the carrier: the restraint stops the "
        "draw-in of the edge and its lift-off, stiffening the membrane response."
    ),
    params=(
        EffectParam(
            "stiffness_mn_m2",
            "MN/m per m",
            0.0,
            0.0,
            1000.0,
            "[A] 0 (free edge, straps only) to 1e9 N/m per m of edge (held as in a frame)",
        ),
        EffectParam(
            "damping_ratio",
            "1",
            0.1,
            0.0,
            1.0,
            "[A] fraction of critical damping of the edge node on its spring",
        ),
    ),
    channels=EDGE_CHANNELS,
    source="PHYSICS.md 2.2 (edge free on the body); kernels.timeloop source rows of kind 3",
    equations="f = -k (x - x0) - c v on the edge node, r and w; k = k_line R_edge, "
    "c = 2 zeta sqrt(k m)",
    apply=apply_edge_support,
)

EFFECTS = (LAMINATE_DELAMINATION, EDGE_SUPPORT)
