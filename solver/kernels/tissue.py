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
import numpy as np

from .ledger import HOURGLASS, INTERNAL, VISCOUS
from .tissue_laws import LOCK_CAP, material_update_pre
from .tissue_materials import (
    C_CS_C,
    C_ETA,
    C_G,
    C_HG_BULK,
    C_HG_SCALE,
    C_K,
    C_MODEL,
    C_MU_MAX_EFF,
    C_PRONY_G1,
    C_PRONY_G2,
    C_RHO0,
    C_STIFFENING,
    ELASTIC,
    H_Q,
    H_SEL,
    H_V0,
    LUNG,
)

STATUS_OK = 0
STATUS_INVERTED = 1
STATUS_NONFINITE = 2

# The elements are updated in blocks of BLOCK, each in five loops over the block: gather (the
# nodes' coordinates and velocities and the element's data into contiguous rows of a scratch
# array); kinematics, geometry and the stress laws of the plain materials (branch-free, so LLVM
# vectorises it); the other stress laws, one element at a time (they branch); stress to forces
# (branch-free, vectorised); and, in element order, the state, the scatter of the forces and
# the energy sums. Every quantity is computed by the same expression as in a single element
# loop, and forces and energies are added in element order, so the results are those of the
# single loop, bit for bit.
BLOCK = 32
# how an element's stress law is evaluated (per material row)
KIND_ELASTIC = 0.0  # ELASTIC without rate or Prony terms: in the vectorised loop
KIND_LUNG = 1.0  # LUNG: in the vectorised loop
KIND_OTHER = 2.0  # every other law: material_update_pre, one element at a time
# scratch rows (each BLOCK long): gathered inputs
R1, R2, R3, R4, Z1, Z2, Z3, Z4 = range(0, 8)
VR1, VR2, VR3, VR4, VZ1, VZ2, VZ3, VZ4 = range(8, 16)
V0, RHO0, KMAT, QOLD, HGR, HGZ, KIND, GMOD, STIFF, ETA_M, MU_MAX, HGS, HGB = range(16, 29)
S0_RR, S0_ZZ, S0_TT, S0_RZ, A_RR, A_ZZ, A_TT, A_RZ = range(29, 37)
# kinematics and geometry
D_RR, D_ZZ, D_TT, D_RZ, WDT, TR_D, HVOL, AREA, VOL, JAC, FAIL = range(37, 48)
E_RR, E_ZZ, E_TT, INV_JAC, K_JAC, RHO, LENGTH = range(48, 55)
BR1, BR2, BZ1, BZ2, G1, G2, G3, G4, QD_R, QD_Z, BB = range(55, 66)
# stress laws: new stress, new elastic deviator (plain laws), p, M, eta, M_hg
S_RR, S_ZZ, S_TT, S_RZ, N_RR, N_ZZ, N_TT, N_RZ, P, M_WAVE, ETA, M_HG = range(66, 78)
# forces, energies, outputs
Q, DT_E, W_INT, W_Q, W_HG, H_R, H_Z, VM, FINITE = range(78, 87)
F1R, F2R, F3R, F4R, F1Z, F2Z, F3Z, F4Z = range(87, 95)
N_ROWS = 95


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _law_kinds(mat_table):
    """KIND_* of each material row."""
    kinds = np.empty(mat_table.shape[0])
    for m in range(mat_table.shape[0]):
        model = int(mat_table[m, C_MODEL])
        plain = not (
            mat_table[m, C_CS_C] > 0.0 or mat_table[m, C_PRONY_G1] > 0.0
            or mat_table[m, C_PRONY_G2] > 0.0
        )  # fmt: skip
        if model == ELASTIC and plain:
            kinds[m] = KIND_ELASTIC
        elif model == LUNG:
            kinds[m] = KIND_LUNG
        else:
            kinds[m] = KIND_OTHER
    return kinds


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _gather(s, e0, nb, x, v, conn, mat, mat_table, kinds, stress, hist, hg):
    for j in range(nb):
        e = e0 + j
        # unsigned indices: numba then skips the negative-index wraparound on every access
        n1 = numba.uint64(conn[e, 0])
        n2 = numba.uint64(conn[e, 1])
        n3 = numba.uint64(conn[e, 2])
        n4 = numba.uint64(conn[e, 3])
        m = numba.uint64(mat[e])
        s[R1 * BLOCK + j] = x[n1, 0]
        s[R2 * BLOCK + j] = x[n2, 0]
        s[R3 * BLOCK + j] = x[n3, 0]
        s[R4 * BLOCK + j] = x[n4, 0]
        s[Z1 * BLOCK + j] = x[n1, 1]
        s[Z2 * BLOCK + j] = x[n2, 1]
        s[Z3 * BLOCK + j] = x[n3, 1]
        s[Z4 * BLOCK + j] = x[n4, 1]
        s[VR1 * BLOCK + j] = v[n1, 0]
        s[VR2 * BLOCK + j] = v[n2, 0]
        s[VR3 * BLOCK + j] = v[n3, 0]
        s[VR4 * BLOCK + j] = v[n4, 0]
        s[VZ1 * BLOCK + j] = v[n1, 1]
        s[VZ2 * BLOCK + j] = v[n2, 1]
        s[VZ3 * BLOCK + j] = v[n3, 1]
        s[VZ4 * BLOCK + j] = v[n4, 1]
        s[V0 * BLOCK + j] = hist[e, H_V0]
        s[QOLD * BLOCK + j] = hist[e, H_Q]
        s[RHO0 * BLOCK + j] = mat_table[m, C_RHO0]
        s[KMAT * BLOCK + j] = mat_table[m, C_K]
        s[HGR * BLOCK + j] = hg[e, 0]
        s[HGZ * BLOCK + j] = hg[e, 1]
        s[KIND * BLOCK + j] = kinds[m]
        s[GMOD * BLOCK + j] = mat_table[m, C_G]
        s[STIFF * BLOCK + j] = mat_table[m, C_STIFFENING]
        s[ETA_M * BLOCK + j] = mat_table[m, C_ETA]
        s[MU_MAX * BLOCK + j] = mat_table[m, C_MU_MAX_EFF]
        s[HGS * BLOCK + j] = mat_table[m, C_HG_SCALE]
        s[HGB * BLOCK + j] = mat_table[m, C_HG_BULK]
        s[S0_RR * BLOCK + j] = stress[e, 0]
        s[S0_ZZ * BLOCK + j] = stress[e, 1]
        s[S0_TT * BLOCK + j] = stress[e, 2]
        s[S0_RZ * BLOCK + j] = stress[e, 3]
        s[A_RR * BLOCK + j] = hist[e, H_SEL]
        s[A_ZZ * BLOCK + j] = hist[e, H_SEL + 1]
        s[A_TT * BLOCK + j] = hist[e, H_SEL + 2]
        s[A_RZ * BLOCK + j] = hist[e, H_SEL + 3]


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _kinematics(s, nb, dt):
    hdt = 0.5 * dt
    for j in range(nb):
        r1 = s[R1 * BLOCK + j]
        r2 = s[R2 * BLOCK + j]
        r3 = s[R3 * BLOCK + j]
        r4 = s[R4 * BLOCK + j]
        z1 = s[Z1 * BLOCK + j]
        z2 = s[Z2 * BLOCK + j]
        z3 = s[Z3 * BLOCK + j]
        z4 = s[Z4 * BLOCK + j]
        vr1 = s[VR1 * BLOCK + j]
        vr2 = s[VR2 * BLOCK + j]
        vr3 = s[VR3 * BLOCK + j]
        vr4 = s[VR4 * BLOCK + j]
        vz1 = s[VZ1 * BLOCK + j]
        vz2 = s[VZ2 * BLOCK + j]
        vz3 = s[VZ3 * BLOCK + j]
        vz4 = s[VZ4 * BLOCK + j]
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
        jac = vol / s[V0 * BLOCK + j]
        # failure code: the mid-step check first, then the new step's (as the single loop)
        fail_h = STATUS_NONFINITE if math.isnan(a2h + rbar_h) else STATUS_INVERTED
        fail_n = STATUS_NONFINITE if math.isnan(area + jac) else STATUS_INVERTED
        ok_h = (a2h > 0.0) & (rbar_h > 0.0)
        ok_n = (area > 0.0) & (jac > 0.0)
        s[FAIL * BLOCK + j] = STATUS_OK if (ok_h & ok_n) else (fail_n if ok_h else fail_h)
        tr3 = (d_rr + d_zz + d_tt) / 3.0
        s[E_RR * BLOCK + j] = d_rr - tr3
        s[E_ZZ * BLOCK + j] = d_zz - tr3
        s[E_TT * BLOCK + j] = d_tt - tr3
        kmat = s[KMAT * BLOCK + j]
        inv_jac = 1.0 / jac
        k_jac = kmat / jac
        s[INV_JAC * BLOCK + j] = inv_jac
        s[K_JAC * BLOCK + j] = k_jac
        s[RHO * BLOCK + j] = s[RHO0 * BLOCK + j] / jac
        diag2 = max(r13 * r13 + z13 * z13, r24 * r24 + z24 * z24)
        s[LENGTH * BLOCK + j] = area / math.sqrt(diag2)
        s[D_RR * BLOCK + j] = d_rr
        s[D_ZZ * BLOCK + j] = d_zz
        s[D_TT * BLOCK + j] = d_tt
        s[D_RZ * BLOCK + j] = d_rz
        s[WDT * BLOCK + j] = wdt
        s[TR_D * BLOCK + j] = tr_d
        s[HVOL * BLOCK + j] = hdt * vol_h
        s[AREA * BLOCK + j] = area
        s[VOL * BLOCK + j] = vol
        s[JAC * BLOCK + j] = jac
        # b at n+1 and the hourglass shape vector
        inv = 1.0 / a2
        br1 = z24 * inv
        br2 = -z13 * inv
        bz1 = -r24 * inv
        bz2 = r13 * inv
        hr = r1 - r2 + r3 - r4
        hz = z1 - z2 + z3 - z4
        g1 = 0.25 * (1.0 - hr * br1 - hz * bz1)
        g2 = 0.25 * (-1.0 - hr * br2 - hz * bz2)
        g3 = 0.25 * (1.0 + hr * br1 + hz * bz1)
        g4 = 0.25 * (-1.0 + hr * br2 + hz * bz2)
        s[BR1 * BLOCK + j] = br1
        s[BR2 * BLOCK + j] = br2
        s[BZ1 * BLOCK + j] = bz1
        s[BZ2 * BLOCK + j] = bz2
        s[G1 * BLOCK + j] = g1
        s[G2 * BLOCK + j] = g2
        s[G3 * BLOCK + j] = g3
        s[G4 * BLOCK + j] = g4
        s[QD_R * BLOCK + j] = g1 * vr1 + g2 * vr2 + g3 * vr3 + g4 * vr4
        s[QD_Z * BLOCK + j] = g1 * vz1 + g2 * vz2 + g3 * vz3 + g4 * vz4
        s[BB * BLOCK + j] = br1 * br1 + br2 * br2 + bz1 * bz1 + bz2 * bz2
        # the plain stress laws (material_update_pre's ELASTIC without rate or Prony terms,
        # and LUNG), both evaluated and one chosen; the other kinds are overwritten later
        e_rr = d_rr - tr3
        e_zz = d_zz - tr3
        e_tt = d_tt - tr3
        gmod = s[GMOD * BLOCK + j]
        stiff = 1.0 + s[STIFF * BLOCK + j]
        # LUNG: locking_pressure(k0, mu, mu_max)
        mu = 1.0 - jac
        mu_max = s[MU_MAX * BLOCK + j]
        k0 = kmat * stiff
        xl = mu / mu_max
        dl = 1.0 / (1.0 - xl)
        dcap = 1.0 / (1.0 - LOCK_CAP)
        if mu <= 0.0:
            p_lung = k0 * mu
            dpdmu = k0
        elif xl < LOCK_CAP:
            p_lung = k0 * mu * dl
            dpdmu = k0 * dl * dl
        else:
            p_lung = k0 * LOCK_CAP * mu_max * dcap + k0 * dcap * dcap * (mu - LOCK_CAP * mu_max)
            dpdmu = k0 * dcap * dcap
        lung = s[KIND * BLOCK + j] == KIND_LUNG
        if lung:
            p = p_lung
            g = gmod
            k_t = jac * dpdmu
        else:
            p = kmat * (inv_jac - 1.0)
            g = gmod * stiff
            k_t = k_jac
        # _rotate_add of the elastic deviator with c = 2 G dt
        c = 2.0 * g * dt
        a_rr = s[A_RR * BLOCK + j]
        a_zz = s[A_ZZ * BLOCK + j]
        a_rz = s[A_RZ * BLOCK + j]
        rot = 2.0 * wdt * a_rz
        n_rr = a_rr + rot + c * e_rr
        n_zz = a_zz - rot + c * e_zz
        n_tt = s[A_TT * BLOCK + j] + c * e_tt
        n_rz = a_rz + wdt * (a_zz - a_rr) + c * d_rz
        s[N_RR * BLOCK + j] = n_rr
        s[N_ZZ * BLOCK + j] = n_zz
        s[N_TT * BLOCK + j] = n_tt
        s[N_RZ * BLOCK + j] = n_rz
        eta = s[ETA_M * BLOCK + j]
        if eta > 0.0:
            ce = 2.0 * eta
            n_rr += ce * e_rr
            n_zz += ce * e_zz
            n_tt += ce * e_tt
            n_rz += ce * d_rz
        s[S_RR * BLOCK + j] = n_rr - p
        s[S_ZZ * BLOCK + j] = n_zz - p
        s[S_TT * BLOCK + j] = n_tt - p
        s[S_RZ * BLOCK + j] = n_rz
        s[P * BLOCK + j] = p
        s[M_WAVE * BLOCK + j] = k_t + 4.0 / 3.0 * g
        s[ETA * BLOCK + j] = eta
        s[M_HG * BLOCK + j] = s[HGS * BLOCK + j] * (2.0 * g + s[HGB * BLOCK + j] * k_t)


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _laws(s, e0, nb, mat, mat_table, stress, hist, dt):
    for j in range(nb):
        if s[KIND * BLOCK + j] != KIND_OTHER or s[FAIL * BLOCK + j] != STATUS_OK:
            continue
        e = e0 + j
        m = numba.uint64(mat[e])
        p, m_wave, eta, m_hg = material_update_pre(
            mat_table, m, e, s[E_RR * BLOCK + j], s[E_ZZ * BLOCK + j], s[E_TT * BLOCK + j],
            s[D_RZ * BLOCK + j], s[WDT * BLOCK + j], dt, s[JAC * BLOCK + j],
            s[INV_JAC * BLOCK + j], s[K_JAC * BLOCK + j], stress, hist,
        )  # fmt: skip
        s[P * BLOCK + j] = p
        s[M_WAVE * BLOCK + j] = m_wave
        s[ETA * BLOCK + j] = eta
        s[M_HG * BLOCK + j] = m_hg
        s[S_RR * BLOCK + j] = stress[e, 0]
        s[S_ZZ * BLOCK + j] = stress[e, 1]
        s[S_TT * BLOCK + j] = stress[e, 2]
        s[S_RZ * BLOCK + j] = stress[e, 3]


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _forces(s, nb, q1, q2, hg_coef, dt):
    hdt = 0.5 * dt
    for j in range(nb):
        rho = s[RHO * BLOCK + j]
        length = s[LENGTH * BLOCK + j]
        tr_d = s[TR_D * BLOCK + j]
        eta = s[ETA * BLOCK + j]
        hvol = s[HVOL * BLOCK + j]
        s_rr = s[S_RR * BLOCK + j]
        s_zz = s[S_ZZ * BLOCK + j]
        s_tt = s[S_TT * BLOCK + j]
        s_rz = s[S_RZ * BLOCK + j]
        c = math.sqrt(s[M_WAVE * BLOCK + j] / rho)
        # bulk viscosity q and the stable step (bulk_viscosity.py, written out here)
        q = (
            0.0 if tr_d >= 0.0
            else rho * length * (q1 * length * tr_d * tr_d - q2 * c * tr_d)
        )  # fmt: skip
        q_extra = 4.0 * eta / (3.0 * rho * length)
        qs = q2 * c + q1 * length * abs(tr_d) + q_extra
        dt_e = length / (qs + math.sqrt(qs * qs + c * c))
        s[W_INT * BLOCK + j] = (
            (s[S0_RR * BLOCK + j] + s_rr) * s[D_RR * BLOCK + j]
            + (s[S0_ZZ * BLOCK + j] + s_zz) * s[D_ZZ * BLOCK + j]
            + (s[S0_TT * BLOCK + j] + s_tt) * s[D_TT * BLOCK + j]
            + 2.0 * (s[S0_RZ * BLOCK + j] + s_rz) * s[D_RZ * BLOCK + j]
        ) * hvol  # fmt: skip
        s[W_Q * BLOCK + j] = (s[QOLD * BLOCK + j] + q) * tr_d * hvol
        # forces from the stress plus q at n+1 (b at n+1)
        vol = s[VOL * BLOCK + j]
        br1 = s[BR1 * BLOCK + j]
        br2 = s[BR2 * BLOCK + j]
        bz1 = s[BZ1 * BLOCK + j]
        bz2 = s[BZ2 * BLOCK + j]
        f_rr = s_rr - q
        f_zz = s_zz - q
        t_r1 = vol * (f_rr * br1 + s_rz * bz1)
        t_r2 = vol * (f_rr * br2 + s_rz * bz2)
        t_z1 = vol * (s_rz * br1 + f_zz * bz1)
        t_z2 = vol * (s_rz * br2 + f_zz * bz2)
        hoop = 0.25 * s[AREA * BLOCK + j] * (s_tt - q)
        # hourglass (FB stiffness form)
        qd_r = s[QD_R * BLOCK + j]
        qd_z = s[QD_Z * BLOCK + j]
        k_hg = hg_coef * s[M_HG * BLOCK + j] * vol * 2.0 * s[BB * BLOCK + j]
        h_r = s[HGR * BLOCK + j]
        h_z = s[HGZ * BLOCK + j]
        wdt = s[WDT * BLOCK + j]
        h_r0 = h_r + wdt * h_z
        h_z0 = h_z - wdt * h_r
        h_r = h_r0 + dt * k_hg * qd_r
        h_z = h_z0 + dt * k_hg * qd_z
        s[H_R * BLOCK + j] = h_r
        s[H_Z * BLOCK + j] = h_z
        s[W_HG * BLOCK + j] = hdt * ((h_r0 + h_r) * qd_r + (h_z0 + h_z) * qd_z)
        g1 = s[G1 * BLOCK + j]
        g2 = s[G2 * BLOCK + j]
        g3 = s[G3 * BLOCK + j]
        g4 = s[G4 * BLOCK + j]
        s[F1R * BLOCK + j] = t_r1 + hoop + h_r * g1
        s[F2R * BLOCK + j] = t_r2 + hoop + h_r * g2
        s[F3R * BLOCK + j] = -t_r1 + hoop + h_r * g3
        s[F4R * BLOCK + j] = -t_r2 + hoop + h_r * g4
        s[F1Z * BLOCK + j] = t_z1 + h_z * g1
        s[F2Z * BLOCK + j] = t_z2 + h_z * g2
        s[F3Z * BLOCK + j] = -t_z1 + h_z * g3
        s[F4Z * BLOCK + j] = -t_z2 + h_z * g4
        d1 = s_rr - s_zz
        d2 = s_zz - s_tt
        d3 = s_tt - s_rr
        vm = math.sqrt(0.5 * (d1 * d1 + d2 * d2 + d3 * d3) + 3.0 * s_rz * s_rz)
        s[VM * BLOCK + j] = vm
        s[Q * BLOCK + j] = q
        s[DT_E * BLOCK + j] = dt_e
        s[FINITE * BLOCK + j] = math.isfinite(s[P * BLOCK + j] + vm + q + dt_e + h_r + h_z)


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
    alone if fine; a failed element is left as it was and adds no force. Returns the smallest
    stable step ``l/(Q + sqrt(Q^2 + c^2))`` (no TSSFAC).
    """
    ne = conn.shape[0]
    dt_min = 1.0e30
    w_int = 0.0
    w_q = 0.0
    w_hg = 0.0
    s = np.empty(N_ROWS * BLOCK)
    kinds = _law_kinds(mat_table)
    for e0 in range(0, ne, BLOCK):
        nb = min(BLOCK, ne - e0)
        _gather(s, e0, nb, x, v, conn, mat, mat_table, kinds, stress, hist, hg)
        _kinematics(s, nb, dt)
        _laws(s, e0, nb, mat, mat_table, stress, hist, dt)
        _forces(s, nb, q1, q2, hg_coef, dt)
        # in element order: failures, state, energies and the scatter of the forces
        for j in range(nb):
            e = e0 + j
            fail = s[FAIL * BLOCK + j]
            if fail != STATUS_OK:
                if status[0] == 0:
                    status[0] = int(fail)
                    status[1] = e
                continue
            n1 = numba.uint64(conn[e, 0])
            n2 = numba.uint64(conn[e, 1])
            n3 = numba.uint64(conn[e, 2])
            n4 = numba.uint64(conn[e, 3])
            if s[KIND * BLOCK + j] != KIND_OTHER:
                stress[e, 0] = s[S_RR * BLOCK + j]
                stress[e, 1] = s[S_ZZ * BLOCK + j]
                stress[e, 2] = s[S_TT * BLOCK + j]
                stress[e, 3] = s[S_RZ * BLOCK + j]
                hist[e, H_SEL] = s[N_RR * BLOCK + j]
                hist[e, H_SEL + 1] = s[N_ZZ * BLOCK + j]
                hist[e, H_SEL + 2] = s[N_TT * BLOCK + j]
                hist[e, H_SEL + 3] = s[N_RZ * BLOCK + j]
            hist[e, H_Q] = s[Q * BLOCK + j]
            hg[e, 0] = s[H_R * BLOCK + j]
            hg[e, 1] = s[H_Z * BLOCK + j]
            w_int += s[W_INT * BLOCK + j]
            w_q -= s[W_Q * BLOCK + j]
            w_hg += s[W_HG * BLOCK + j]
            f[n1, 0] -= s[F1R * BLOCK + j]
            f[n2, 0] -= s[F2R * BLOCK + j]
            f[n3, 0] -= s[F3R * BLOCK + j]
            f[n4, 0] -= s[F4R * BLOCK + j]
            f[n1, 1] -= s[F1Z * BLOCK + j]
            f[n2, 1] -= s[F2Z * BLOCK + j]
            f[n3, 1] -= s[F3Z * BLOCK + j]
            f[n4, 1] -= s[F4Z * BLOCK + j]
            elem_pressure[e] = s[P * BLOCK + j]
            elem_vm[e] = s[VM * BLOCK + j]
            if s[FINITE * BLOCK + j] == 0.0:
                if status[0] == 0:
                    status[0] = STATUS_NONFINITE
                    status[1] = e
            dt_e = s[DT_E * BLOCK + j]
            if dt_e < dt_min:
                dt_min = dt_e
    ledger[INTERNAL] += w_int
    ledger[VISCOUS] += w_q
    ledger[HOURGLASS] += w_hg
    return dt_min
