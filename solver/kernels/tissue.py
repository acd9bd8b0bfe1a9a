"""2D axisymmetric Lagrangian tissue kernel: one-point quads, q, FB hourglass stiffness.

Element (PHYSICS.md 2.3), coordinates (r, z), per radian, nodes counter-clockwise in (r, z):

- one-point (centroid) B matrix of the bilinear quad [L: Flanagan & Belytschko, IJNME 17 (1981)
  679, eq. 14]: ``b_r = [z24, z31, z42, z13] / 2A``, ``b_z = [r42, r13, r24, r31] / 2A``;
- volume-weighted axisymmetry: ``V = r_bar A`` (r_bar the mean nodal radius), hoop rate
  ``D_tt = mean(v_r) / r_bar`` and nodal forces
  ``f_ra = -(V (s_rr b_ra + s_rz b_za) + A s_tt / 4)``, ``f_za = -V (s_rz b_ra + s_zz b_za)``,
  which are exactly the virtual power of ``V s:D``, so ``dV/dt = V tr(D)`` holds discretely
  and the hoop term needs no division by r on the axis [L: Belytschko, Liu & Moran 2000, 4.5;
  LS-DYNA's volume-weighted 2D solid];
- one-point integration is mean dilatation, so nearly incompressible tissue does not lock;
- D and the spin come from the mid-step geometry ``x - dt/2 v``, forces from the new one;
- Flanagan-Belytschko hourglass control, stiffness form:
  ``gamma = (h - (h.r) b_r - (h.z) b_z) / 4``,
  ``h = [1, -1, 1, -1]``, generalised forces ``Q_i += dt k qdot_i`` with ``qdot_i = gamma.v_i``,
  ``k = hg_coef M_hg r_bar A (b.b)`` with ``M_hg = hg_scale (2 G + hg_bulk K_t)`` of the
  material (``tissue_laws.py``): FB's 2 mu stiffness, scaled by the element's size, plus a
  small bulk part; Q is Jaumann-rotated and ``f_ia = -Q_i gamma_a``;
- bulk viscosity q of LS-DYNA (``bulk_viscosity.py``) added to the pressure in the forces;
- energies booked by the trapezoid rule over the step, per radian: ``INTERNAL += dt V_h
  (s_n + s_{n+1})/2 : D``, ``VISCOUS += -dt V_h (q_n + q_{n+1})/2 tr(D)``, ``HOURGLASS += dt
  (Q_n + Q_{n+1})/2 . qdot``.
"""

from __future__ import annotations

import math

import numba

from .bulk_viscosity import bulk_viscosity_q, stable_time_step
from .ledger import HOURGLASS, INTERNAL, VISCOUS
from .tissue_laws import material_update
from .tissue_materials import C_RHO0, H_Q, H_V0

STATUS_OK = 0
STATUS_INVERTED = 1
STATUS_NONFINITE = 2


@numba.njit(cache=True, nogil=True, error_model="numpy")
def tissue_forces(
    x, v, conn, mat, mat_table, stress, hist, hg, q1, q2, hg_coef, dt, f, ledger,
    elem_pressure, elem_vm, status,
):  # fmt: skip
    """Update all tissue elements to step n+1 and ADD their internal forces to ``f``.

    x (nn, 2) positions at n+1; v (nn, 2) velocities at n+1/2; conn (ne, 4) int64 nodes CCW
    (non-negative: they index without wraparound); mat (ne,) int64 rows of mat_table
    (nmat, N_COLS), non-negative; stress (ne, 4) Cauchy rr, zz, tt, rz
    (in: n, out: n+1); hist (ne, N_HIST); hg (ne, 2) hourglass forces Q_r, Q_z; q1, q2 bulk
    viscosity coefficients; hg_coef hourglass stiffness coefficient (0.05-0.15); dt the step
    x_n -> x_{n+1} (0 for the initial force evaluation: no state change, no energy booked);
    f (nn, 2) forces per radian (added to); ledger (N_SLOTS,) per radian, INTERNAL, VISCOUS,
    HOURGLASS added to; elem_pressure, elem_vm (ne,) outputs (p without q, von Mises);
    status (2,) int64: [code, element] of the first failure (1 inverted, 2 NaN/Inf), left
    alone if fine. Returns the smallest stable step ``l/(Q + sqrt(Q^2 + c^2))`` (no TSSFAC).
    """
    ne = conn.shape[0]
    hdt = 0.5 * dt
    dt_min = 1.0e30
    w_int = 0.0
    w_q = 0.0
    w_hg = 0.0
    for e in range(ne):
        # unsigned indices: numba then skips the negative-index wraparound on every access
        n1 = numba.uint64(conn[e, 0])
        n2 = numba.uint64(conn[e, 1])
        n3 = numba.uint64(conn[e, 2])
        n4 = numba.uint64(conn[e, 3])
        vr1 = v[n1, 0]
        vr2 = v[n2, 0]
        vr3 = v[n3, 0]
        vr4 = v[n4, 0]
        vz1 = v[n1, 1]
        vz2 = v[n2, 1]
        vz3 = v[n3, 1]
        vz4 = v[n4, 1]
        r1 = x[n1, 0]
        r2 = x[n2, 0]
        r3 = x[n3, 0]
        r4 = x[n4, 0]
        z1 = x[n1, 1]
        z2 = x[n2, 1]
        z3 = x[n3, 1]
        z4 = x[n4, 1]
        # mid-step geometry: deformation rate and spin
        r13 = (r1 - r3) - hdt * (vr1 - vr3)
        r24 = (r2 - r4) - hdt * (vr2 - vr4)
        z13 = (z1 - z3) - hdt * (vz1 - vz3)
        z24 = (z2 - z4) - hdt * (vz2 - vz4)
        a2h = r13 * z24 - r24 * z13  # 2 A at n+1/2 (= (r3-r1)(z4-z2) - (r4-r2)(z3-z1))
        rbar_h = 0.25 * (r1 + r2 + r3 + r4) - hdt * 0.25 * (vr1 + vr2 + vr3 + vr4)
        vr13 = vr1 - vr3
        vr24 = vr2 - vr4
        vz13 = vz1 - vz3
        vz24 = vz2 - vz4
        if not (a2h > 0.0 and rbar_h > 0.0):
            if status[0] == 0:
                status[0] = STATUS_NONFINITE if math.isnan(a2h + rbar_h) else STATUS_INVERTED
                status[1] = e
            continue
        inv = 1.0 / a2h
        # b_r1 = z24/2A, b_r2 = z31/2A; b_z1 = r42/2A, b_z2 = r13/2A (b3 = -b1, b4 = -b2)
        d_rr = (z24 * vr13 - z13 * vr24) * inv
        dvr_dz = (-r24 * vr13 + r13 * vr24) * inv
        dvz_dr = (z24 * vz13 - z13 * vz24) * inv
        d_zz = (-r24 * vz13 + r13 * vz24) * inv
        d_tt = 0.25 * (vr1 + vr2 + vr3 + vr4) / rbar_h
        d_rz = 0.5 * (dvr_dz + dvz_dr)
        wdt = 0.5 * (dvr_dz - dvz_dr) * dt
        tr_d = d_rr + d_zz + d_tt
        vol_h = 0.5 * rbar_h * a2h
        # new geometry
        r13 = r1 - r3
        r24 = r2 - r4
        z13 = z1 - z3
        z24 = z2 - z4
        a2 = r13 * z24 - r24 * z13
        area = 0.5 * a2
        rbar = 0.25 * (r1 + r2 + r3 + r4)
        vol = rbar * area
        m = numba.uint64(mat[e])
        jac = vol / hist[e, H_V0]
        if not (area > 0.0 and jac > 0.0):
            if status[0] == 0:
                status[0] = STATUS_NONFINITE if math.isnan(area + jac) else STATUS_INVERTED
                status[1] = e
            continue
        s0_rr = stress[e, 0]
        s0_zz = stress[e, 1]
        s0_tt = stress[e, 2]
        s0_rz = stress[e, 3]
        p, m_wave, eta, m_hg = material_update(
            mat_table, m, e, d_rr, d_zz, d_tt, d_rz, wdt, dt, jac, stress, hist
        )
        s_rr = stress[e, 0]
        s_zz = stress[e, 1]
        s_tt = stress[e, 2]
        s_rz = stress[e, 3]
        rho = mat_table[m, C_RHO0] / jac
        c = math.sqrt(m_wave / rho)
        diag2 = max(r13 * r13 + z13 * z13, r24 * r24 + z24 * z24)
        length = area / math.sqrt(diag2)
        q = bulk_viscosity_q(rho, length, c, tr_d, q1, q2)
        q_extra = 4.0 * eta / (3.0 * rho * length)
        dt_e = stable_time_step(length, c, tr_d, q1, q2, q_extra)
        q_old = hist[e, H_Q]
        hist[e, H_Q] = q
        w_int += (
            (s0_rr + s_rr) * d_rr + (s0_zz + s_zz) * d_zz + (s0_tt + s_tt) * d_tt
            + 2.0 * (s0_rz + s_rz) * d_rz
        ) * (hdt * vol_h)  # fmt: skip
        w_q -= (q_old + q) * tr_d * (hdt * vol_h)
        # forces from the stress plus q at n+1 (b at n+1)
        inv = 1.0 / a2
        br1 = z24 * inv
        br2 = -z13 * inv
        bz1 = -r24 * inv
        bz2 = r13 * inv
        f_rr = s_rr - q
        f_zz = s_zz - q
        t_r1 = vol * (f_rr * br1 + s_rz * bz1)
        t_r2 = vol * (f_rr * br2 + s_rz * bz2)
        t_z1 = vol * (s_rz * br1 + f_zz * bz1)
        t_z2 = vol * (s_rz * br2 + f_zz * bz2)
        hoop = 0.25 * area * (s_tt - q)
        # hourglass (FB stiffness form)
        hr = r1 - r2 + r3 - r4
        hz = z1 - z2 + z3 - z4
        g1 = 0.25 * (1.0 - hr * br1 - hz * bz1)
        g2 = 0.25 * (-1.0 - hr * br2 - hz * bz2)
        g3 = 0.25 * (1.0 + hr * br1 + hz * bz1)
        g4 = 0.25 * (-1.0 + hr * br2 + hz * bz2)
        qd_r = g1 * vr1 + g2 * vr2 + g3 * vr3 + g4 * vr4
        qd_z = g1 * vz1 + g2 * vz2 + g3 * vz3 + g4 * vz4
        k_hg = (
            hg_coef * m_hg * vol
            * 2.0 * (br1 * br1 + br2 * br2 + bz1 * bz1 + bz2 * bz2)
        )  # fmt: skip
        h_r = hg[e, 0]
        h_z = hg[e, 1]
        h_r0 = h_r + wdt * h_z
        h_z0 = h_z - wdt * h_r
        h_r = h_r0 + dt * k_hg * qd_r
        h_z = h_z0 + dt * k_hg * qd_z
        hg[e, 0] = h_r
        hg[e, 1] = h_z
        w_hg += hdt * ((h_r0 + h_r) * qd_r + (h_z0 + h_z) * qd_z)
        f[n1, 0] -= t_r1 + hoop + h_r * g1
        f[n2, 0] -= t_r2 + hoop + h_r * g2
        f[n3, 0] -= -t_r1 + hoop + h_r * g3
        f[n4, 0] -= -t_r2 + hoop + h_r * g4
        f[n1, 1] -= t_z1 + h_z * g1
        f[n2, 1] -= t_z2 + h_z * g2
        f[n3, 1] -= -t_z1 + h_z * g3
        f[n4, 1] -= -t_z2 + h_z * g4
        elem_pressure[e] = p
        d1 = s_rr - s_zz
        d2 = s_zz - s_tt
        d3 = s_tt - s_rr
        vm = math.sqrt(0.5 * (d1 * d1 + d2 * d2 + d3 * d3) + 3.0 * s_rz * s_rz)
        elem_vm[e] = vm
        if not math.isfinite(p + vm + q + dt_e + h_r + h_z):
            if status[0] == 0:
                status[0] = STATUS_NONFINITE
                status[1] = e
        if dt_e < dt_min:
            dt_min = dt_e
    ledger[INTERNAL] += w_int
    ledger[VISCOUS] += w_q
    ledger[HOURGLASS] += w_hg
    return dt_min
