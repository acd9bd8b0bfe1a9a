"""The plate carrier: straps that hold a body-mounted insert on the chest.

PHYSICS.md 2.2 and 2.3.1. A carrier's shoulder straps and cummerbund press the insert's rim onto
the chest with a preload and resist its lifting off with the webbing's stiffness. Modelled as a
tension-only, preloaded spring on the laminate's edge node along the shot line (source kind 7
of ``kernels.timeloop``): force toward the body ``F = max(0, F0 - k w_edge)``, ``F0`` the strap
preload, ``k`` the straps' stiffness, ``w_edge`` the edge's displacement from its position at
contact (positive into the body) [A]. Both are per radian on the axisymmetric insert
(``F0/(2 pi)``, ``k/(2 pi)``). The preload's static set of the chest (tens of micrometres for the
default) is not pre-stressed: the run starts unloaded with the preload applied at contact.

Where a carrier is: every set-up with a body and a free edge (the thorax, the filling block);
the free-standing frame holds its edge itself. ``edge_support`` (the effect) is a restraint
beyond the carrier's.
"""

from __future__ import annotations

import math

import numpy as np

from .kernels import timeloop as tl


def strap_rows(edge_node: int, preload_n: float, stiffness_n_m: float) -> np.ndarray:
    """Source rows (kind 7) of the carrier's straps on the laminate's edge node (SI: N, N/m)."""
    if preload_n < 0.0 or stiffness_n_m < 0.0:
        raise ValueError("the carrier's preload and stiffness must be >= 0")
    if preload_n == 0.0 and stiffness_n_m == 0.0:
        return np.zeros((0, tl.N_SRC))
    row = np.zeros((1, tl.N_SRC))
    row[0, tl.SRC_KIND] = 7.0
    row[0, tl.SRC_INDEX] = float(edge_node)
    row[0, tl.SRC_COMP] = 1.0
    row[0, tl.SRC_AMP] = preload_n / (2.0 * math.pi)
    row[0, tl.SRC_T_ON] = 0.0
    row[0, tl.SRC_T_OFF] = 1.0e30
    row[0, tl.SRC_DAMP] = stiffness_n_m / (2.0 * math.pi)
    return row
