"""Push-only penalty contact between the laminate's back face and the body's surface.

Node-to-surface penalty (PHYSICS.md 2.3, "push-only contact"): each tissue surface node j
at current radius r_j is compared with the plate's back face interpolated at r_j,
``g = z_p(r_j) - z_j``. The force derives from the penalty potential ``1/2 k g^2``, so it is
normal to the (sloped) back face: ``k g`` along the shot line plus ``-k g s`` radially on the
tissue node, ``s = dz_p/dr`` the back face's slope there; without the radial part, tissue
sliding under a bulged plate would release penalty energy the forces never stored. The plate
takes the reactions, shared by the segment's two nodes with the interpolation weights (so
momentum is exactly conserved). No tension, no friction [A].
The penalty stiffness follows LS-DYNA's segment rule k = s M A^2 / V with M = K + 4G/3 of
the surface element and A its tributary area (LS-DYNA Theory Manual, contact penalty).
An initial gap profile (standoff, curvature mismatch, trauma pad) enters through ``gap0``.

The insert's edge is a corner of the laminate: its rim, the face r = R_edge between the back
and the front face, is a contact face too. A tissue node at r_j < R_edge with overlap g > 0
is inside the laminate, and it is pushed out through the nearer of the two faces [L: the
closest-point projection of node-to-surface contact, Wriggers, Computational Contact
Mechanics, 2nd ed., Springer 2006, ch. 4]: through the back face when g <= R_edge - r_j (the
penalty above), or through the rim when the rim is nearer, with the potential ``1/2 k p^2``
of the rim's penetration ``p = R_edge - r_j``, whose force ``k p`` acts radially outward on
the node and inward on the plate's edge node (no dashpot there); the rim is taken parallel
to the shot line, as the back face is offset along it (small slopes at the edge [A]). The
potential ``1/2 k min(g, p)^2`` is continuous and the forces are its exact gradient. Beyond
the edge (r_j >= R_edge) nothing touches the node.
Why the rim: a free edge pressed into the body leaves the tissue just outside it standing
1-2.5 mm proud of the back face. Without a rim a node sliding in under the edge meets its
whole overlap, a potential of ``1/2 k g^2``, in one step; fading the penalty across the last
segment makes that potential continuous but leaves a ramp ``1/2 k g^2`` high over one
segment, a radial force ``1/2 k g^2 / dr`` that a node entering at tens of m/s crosses in a
fraction of a step and is thrown out by. The rim's penetration starts at zero where a node
first touches it, so its spring is the back face's spring turned on its side, inside the same
stable step [A].
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def plate_back_face_z(plate_x, half_thickness, r):
    """Back-face z of the plate at radius r, and the segment index and weight used.

    Linear interpolation between the plate nodes' current positions; the back face is the
    mid-surface offset by h/2 along the shot line (small slopes near the contact patch [A]).
    Beyond the plate's last node returns a very negative z (no contact).
    """
    n = plate_x.shape[0]
    if r >= plate_x[n - 1, 0]:
        return -1.0e30, n - 2, 1.0
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if plate_x[mid, 0] <= r:
            lo = mid
        else:
            hi = mid
    r0 = plate_x[lo, 0]
    r1 = plate_x[lo + 1, 0]
    w = (r - r0) / (r1 - r0) if r1 > r0 else 0.0
    z = (1.0 - w) * plate_x[lo, 1] + w * plate_x[lo + 1, 1] + half_thickness
    return z, lo, w


@numba.njit(cache=True, nogil=True)
def contact_forces(
    plate_x,
    plate_v,
    plate_f,
    half_thickness,
    tissue_x,
    tissue_v,
    tissue_f,
    surface_nodes,
    stiffness,
    damping,
    gap0,
    dt,
    ledger,
    contact_slot,
    potential,
):
    """Add the penalty contact forces to ``plate_f`` and ``tissue_f`` (per radian).

    stiffness[j], damping[j]: penalty stiffness (N/m per radian) and a closing-only dashpot
    (N s/m per radian) of surface node j; gap0[j]: initial gap (m) to subtract from the
    overlap. ``ledger[contact_slot]`` holds the energy the contact pair has taken (J per
    radian): its stored penalty energy, exactly ``sum 1/2 k min(g, p)^2`` at this
    configuration, plus the dashpot's dissipation (its power times dt). ``potential`` (1,)
    carries the stored part between calls, so the slot moves by its change. (Booking the
    springs' power ``F_{n+1} . v_{n+1/2} dt`` instead, a right-point rule, overstates what a
    stiff contact takes by ``pi omega dt / 2`` of an impact's energy: 38 % at omega dt = 0.24
    [A].) Returns the total contact force
    (N per radian).
    """
    total = 0.0
    power = 0.0  # the dashpot's
    stored = 0.0
    edge = plate_x.shape[0] - 1
    r_edge = plate_x[edge, 0]
    for k in range(surface_nodes.shape[0]):
        j = surface_nodes[k]
        zp, seg, w = plate_back_face_z(plate_x, half_thickness, tissue_x[j, 0])
        g = zp - tissue_x[j, 1] - gap0[k]
        if g <= 0.0:
            continue
        p_rim = r_edge - tissue_x[j, 0]
        if p_rim < g:
            # the rim is the nearer face: out radially (module doc)
            fr = stiffness[k] * p_rim
            tissue_f[j, 0] += fr
            plate_f[edge, 0] -= fr
            stored += 0.5 * fr * p_rim
            continue
        vp = (1.0 - w) * plate_v[seg, 1] + w * plate_v[seg + 1, 1]
        vpr = (1.0 - w) * plate_v[seg, 0] + w * plate_v[seg + 1, 0]
        dr = plate_x[seg + 1, 0] - plate_x[seg, 0]
        slope = (plate_x[seg + 1, 1] - plate_x[seg, 1]) / dr if dr > 0.0 else 0.0
        closing = vp - tissue_v[j, 1]
        fn = stiffness[k] * g
        stored += 0.5 * fn * g
        if closing > 0.0:
            f_damp = damping[k] * closing
            fn += f_damp
            # absorbed by the pair: minus the power of the dashpot's forces on both bodies
            power += f_damp * (closing + slope * (tissue_v[j, 0] - vpr))
        fr = -fn * slope
        tissue_f[j, 1] += fn
        tissue_f[j, 0] += fr
        plate_f[seg, 1] -= (1.0 - w) * fn
        plate_f[seg + 1, 1] -= w * fn
        plate_f[seg, 0] -= (1.0 - w) * fr
        plate_f[seg + 1, 0] -= w * fr
        total += fn
    ledger[contact_slot] += stored - potential[0] + power * dt
    potential[0] = stored
    return total


@numba.njit(cache=True, nogil=True)
def contact_stable_dt(stiffness, surface_nodes, tissue_mass):
    """Stable step of the penalty springs alone: 2/omega with omega = sqrt(k/m)."""
    dt = 1.0e30
    for k in range(surface_nodes.shape[0]):
        if stiffness[k] > 0.0:
            m = tissue_mass[surface_nodes[k]]
            d = 2.0 * np.sqrt(m / stiffness[k])
            if d < dt:
                dt = d
    return dt
