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

The insert's edge: beyond the plate's last node there is no back face, and a free edge pressed
into the body leaves the tissue just outside it standing proud of the face (1-2 mm with a
stiff laminate). With a full-strength face up to the edge, a node sliding in under it met that
whole overlap in one step, a potential step of 1/2 k g^2 that the run got for nothing (a fine-
mesh thorax released 1.5 kJ at 1.3 ms, the fine compaction sequence 0.28 kJ). Across the last
segment the penalty therefore fades, ``phi = 1 - w`` (w the position along the segment), so
the potential ``1/2 phi k g^2`` is continuous there; its radial derivative adds
``+1/2 k g^2 / dr`` to the node's radial force (the edge's corner pushing the tissue out) and
the same with opposite sign to the segment's nodes, split by the weights, which is the exact
gradient with respect to their radii [A: a smoothed segment end, in the spirit of LS-DYNA's
segment-extension and penetration-release rules].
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
):
    """Add the penalty contact forces to ``plate_f`` and ``tissue_f`` (per radian).

    stiffness[j], damping[j]: penalty stiffness (N/m per radian) and a closing-only dashpot
    (N s/m per radian) of surface node j; gap0[j]: initial gap (m) to subtract from the
    overlap. Books the work of the contact pair in ``ledger[contact_slot]`` (stored penalty
    energy plus dashpot dissipation). Returns the total contact force (N per radian).
    """
    total = 0.0
    power = 0.0
    n_seg_last = plate_x.shape[0] - 2
    for k in range(surface_nodes.shape[0]):
        j = surface_nodes[k]
        zp, seg, w = plate_back_face_z(plate_x, half_thickness, tissue_x[j, 0])
        g = zp - tissue_x[j, 1] - gap0[k]
        if g <= 0.0:
            continue
        vp = (1.0 - w) * plate_v[seg, 1] + w * plate_v[seg + 1, 1]
        vpr = (1.0 - w) * plate_v[seg, 0] + w * plate_v[seg + 1, 0]
        dr = plate_x[seg + 1, 0] - plate_x[seg, 0]
        slope = (plate_x[seg + 1, 1] - plate_x[seg, 1]) / dr if dr > 0.0 else 0.0
        closing = vp - tissue_v[j, 1]
        fn = stiffness[k] * g
        if closing > 0.0:
            fn += damping[k] * closing
        fr = -fn * slope
        if seg == n_seg_last and dr > 0.0:
            # the insert's edge: the penalty fades to zero across the last segment,
            # phi = 1 - w, so the potential 1/2 phi k g^2 is continuous there (module doc)
            phi = 1.0 - w
            fr = fr * phi + 0.5 * stiffness[k] * g * g / dr
            fn *= phi
        tissue_f[j, 1] += fn
        tissue_f[j, 0] += fr
        plate_f[seg, 1] -= (1.0 - w) * fn
        plate_f[seg + 1, 1] -= w * fn
        plate_f[seg, 0] -= (1.0 - w) * fr
        plate_f[seg + 1, 0] -= w * fr
        total += fn
        # work absorbed by the contact pair: minus the power of its forces on both bodies
        power += fn * closing - fr * (tissue_v[j, 0] - vpr)
    ledger[contact_slot] += power * dt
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
