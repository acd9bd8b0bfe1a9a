"""LS-DYNA artificial bulk viscosity and the stable explicit time step (PHYSICS.md section 3).

[L: LS-DYNA Theory Manual, "Artificial bulk viscosity" and "Time step control"; von Neumann &
Richtmyer, J Appl Phys 21 (1950) 232 for the quadratic term, Landshoff 1955 for the linear one.]
"""

from __future__ import annotations

import math

import numba

Q1_DEFAULT = 1.5  # quadratic coefficient (the paper's Model 1)
Q2_DEFAULT = 0.06  # linear coefficient
TSSFAC = 0.9  # time-step scale factor applied by the driver


@numba.njit(cache=True, nogil=True, error_model="numpy")
def bulk_viscosity_q(rho, length, c, eps_dot, q1, q2):
    """``q = rho l (Q1 l eps_dot^2 - Q2 c eps_dot)`` for ``eps_dot < 0``, else 0.

    rho the current density, l the element length, c the sound speed, eps_dot the volumetric
    strain rate tr(D) (negative in compression); q is a pressure (positive in compression)
    that enters momentum and energy, ``de = -(p + q) dv``.
    """
    if eps_dot >= 0.0:
        return 0.0
    return rho * length * (q1 * length * eps_dot * eps_dot - q2 * c * eps_dot)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def stable_time_step(length, c, eps_dot, q1, q2, q_extra):
    """``dt = l / (Q + sqrt(Q^2 + c^2))`` with ``Q = Q2 c + Q1 l |eps_dot| + q_extra``.

    The caller multiplies by TSSFAC. ``q_extra`` is a further viscous speed (m/s), for example
    a tensor viscosity ``4 eta / (3 rho l)``; 0 if none. Q is taken as in PHYSICS.md 3 (for
    either sign of eps_dot, the conservative reading).
    """
    q = q2 * c + q1 * length * abs(eps_dot) + q_extra
    return length / (q + math.sqrt(q * q + c * c))
