"""Declarations of the backing-laminate effects: delamination, elastic edge restraint.

Implemented in ``solver.effects.laminate_effects`` (bending multiplier, source rows).
"""

from __future__ import annotations

from .base import BODY_CHANNELS, PHYSICAL_CHANNELS, PLATE_CHANNELS, Effect, EffectParam

# the edge acts after the rod has eroded: its length is untouched
EDGE_CHANNELS = PLATE_CHANNELS + ("projectile.velocity",) + BODY_CHANNELS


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
)

EFFECTS = (LAMINATE_DELAMINATION, EDGE_SUPPORT)
