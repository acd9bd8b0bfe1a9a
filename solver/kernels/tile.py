"""The struck tile's crack state: an intact plate until radial and cone cracks pass.

PHYSICS.md 2.1 and 2.3.1. The tile the rod strikes is a layer of the laminate's shell
(``kernels.plate``: an isotropic Mindlin plate on the same nodes, columns S_TILE_*) whose
load-bearing state follows two crack fronts from the rod's edge, both running at the crack speed
``c`` of the conoid (``kernels.penetration``) [L: Florence 1969 AMMRC CR-69-15; Woodward IJIE 9
(1990) 455; the failure phenomenology of struck ceramic: Shockey et al., IJIE 9 (1990) 263]:

- radial cracks: front ``r_rad(t) = a_p + c t``; behind it the tile has no hoop tension and no
  hoop moment (the cracked sectors are petals that still bend and bear radially) [A];
- cone crack: depth ``d(t) = min(h_c, c t cos(theta))`` along the generatrix, base radius
  ``a(t) = a_p + d tan(theta)`` (the conoid, ``penetration.conoid_radius``); inside ``a(t)`` the
  tile bears with the ligament below the comminuted zone, ``h_t = h_0 (1 - d/h_c)``, and not at
  all once the cone reaches the back face (the comminuted conoid is mass only) [A].

Both are irreversible. A tile hit before (a shot sequence) has a crack speed so high that both
fronts are complete at once.
"""

from __future__ import annotations

import numba

from .penetration import PQ_COS_THETA, PQ_CRACK_SPEED, PQ_H_C, PQ_RADIUS, PQ_TAN_THETA
from .plate import S_L0, S_RM0, S_TILE_CONE, S_TILE_H, S_TILE_H0, S_TILE_HOOP


@numba.njit(cache=True, nogil=True, inline="always")
def _covered(front, r_in, length):
    """Fraction of the segment [r_in, r_in + length] inside radius ``front``."""
    return min(max((front - r_in) / length, 0.0), 1.0)


@numba.njit(cache=True, nogil=True, inline="always")
def tile_crack_state(seg_state, projectile_params, t):
    """Update the tile's columns of ``seg_state`` (n-1, N_SEG_STATE) to time t (s): the
    intact-hoop fraction of each segment (radial front), the fraction inside the cone and the
    ligament's thickness; a front crossing a segment covers it in proportion."""
    crack = projectile_params[PQ_CRACK_SPEED] * max(t, 0.0)
    a_p = projectile_params[PQ_RADIUS]
    h_c = projectile_params[PQ_H_C]
    depth = min(h_c, crack * projectile_params[PQ_COS_THETA])
    cone = a_p + depth * projectile_params[PQ_TAN_THETA]
    remaining = 1.0 - depth / h_c if h_c > 0.0 else 0.0
    if remaining < 1e-9:
        remaining = 0.0
    r_radial = a_p + crack
    for e in range(seg_state.shape[0]):
        s = seg_state[e]
        h0 = s[S_TILE_H0]
        if h0 <= 0.0:
            continue
        length = s[S_L0]
        r_in = s[S_RM0] - 0.5 * length
        s[S_TILE_HOOP] = min(s[S_TILE_HOOP], 1.0 - _covered(r_radial, r_in, length))
        s[S_TILE_CONE] = max(s[S_TILE_CONE], _covered(cone, r_in, length))
        s[S_TILE_H] = min(s[S_TILE_H], h0 * remaining)
