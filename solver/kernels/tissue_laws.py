"""Stress laws of the tissue materials (numba), one call per element and step.

``material_update`` takes the deformation rate D (rr, zz, tt, rz; rz the tensor component) at
the mid-step, the spin times dt, the volume ratio J = V/V0 at the new step, and writes the new
Cauchy stress ``stress[e] = s - p I`` (p positive in compression, without bulk viscosity q).
It returns ``(p, M, eta, M_hg)``: the pressure, the tangent P-wave modulus
``M = K_t + 4/3 G_inst = rho c^2`` (stable step and bulk viscosity), the tensor viscosity (step
limit) and the hourglass modulus ``M_hg = hg_scale (2 G_inst + hg_bulk K_t)``: the shear part
is the Flanagan-Belytschko choice (2 mu) and does not lock nearly incompressible tissue; the
bulk part (a small fraction) keeps hourglass modes of very soft or shear-free (lung) material
under control. Column and history names are in ``tissue_materials.py``, which documents each law.

Objectivity: deviatoric state (elastic deviator, Maxwell branches) is rotated with the Jaumann
rate, ``a_dot = W a - a W`` [L: Belytschko, Liu & Moran, Nonlinear Finite Elements, 2000, 5.4].
"""

from __future__ import annotations

import math

import numba

from .tissue_materials import (
    BONE,
    C_CS_C,
    C_CS_P,
    C_CURVE_SCALE,
    C_DAMAGE_CRITICAL,
    C_DAMAGE_EXP,
    C_DAMAGE_S,
    C_DAMAGE_THRESHOLD,
    C_E,
    C_ETA,
    C_G,
    C_HARDENING,
    C_HG_BULK,
    C_HG_SCALE,
    C_HU,
    C_K,
    C_MODEL,
    C_MU_MAX_EFF,
    C_NU,
    C_PRONY_G1,
    C_PRONY_G2,
    C_PRONY_TAU1,
    C_PRONY_TAU2,
    C_SHAPE,
    C_STIFFENING,
    C_YIELD,
    CARTILAGE,
    ELASTIC,
    H_DAMAGE,
    H_EPS_P,
    H_MU_PEAK,
    H_PRONY1,
    H_PRONY2,
    H_SEL,
    HEART,
    LUNG,
)

LOCK_CAP = 0.98  # beyond mu/mu_max = LOCK_CAP the locking law continues linearly (stays finite)

_jit = numba.njit(cache=True, nogil=True, error_model="numpy")
# the laws are inlined into the element loop at numba's IR level: as separate compiled
# functions each call goes through numba's calling convention and costs about a third of the
# tissue kernel's time
_jit_inline = numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")


@_jit_inline
def locking_pressure(k0, mu, mu_max):
    """Compaction law ``p = K0 mu / (1 - mu/mu_max)`` [L: Rice 1983 form; PHYSICS.md 2.3].

    Linear ``K0 mu`` in tension (mu < 0). Past ``mu = LOCK_CAP mu_max`` the curve continues on
    its tangent so that one large step cannot cross the pole (the tangent there is 2500 K0,
    water-like for the lung's K0). Returns ``(p, dp/dmu)``.
    """
    if mu <= 0.0:
        return k0 * mu, k0
    x = mu / mu_max
    if x < LOCK_CAP:
        d = 1.0 / (1.0 - x)
        return k0 * mu * d, k0 * d * d
    d = 1.0 / (1.0 - LOCK_CAP)
    return k0 * LOCK_CAP * mu_max * d + k0 * d * d * (mu - LOCK_CAP * mu_max), k0 * d * d


@_jit_inline
def _rotate_add(hist, e, base, wdt, c, d_rr, d_zz, d_tt, d_rz):
    """Jaumann-rotate the deviator in hist[e, base:base+4] and add ``c * D'``; return it."""
    a_rr = hist[e, base]
    a_zz = hist[e, base + 1]
    a_rz = hist[e, base + 3]
    rot = 2.0 * wdt * a_rz
    n_rr = a_rr + rot + c * d_rr
    n_zz = a_zz - rot + c * d_zz
    n_tt = hist[e, base + 2] + c * d_tt
    n_rz = a_rz + wdt * (a_zz - a_rr) + c * d_rz
    hist[e, base] = n_rr
    hist[e, base + 1] = n_zz
    hist[e, base + 2] = n_tt
    hist[e, base + 3] = n_rz
    return n_rr, n_zz, n_tt, n_rz


@_jit_inline
def _maxwell(hist, e, base, g_i, tau, wdt, dt, d_rr, d_zz, d_tt, d_rz):
    """Maxwell branch ``h_dot + h/tau = 2 G_i D'``, exact for constant D' over the step.

    ``h_{n+1} = exp(-dt/tau) h_n + 2 G_i tau (1 - exp(-dt/tau)) D'`` [L: Simo & Hughes 1998,
    10.3]; h_n Jaumann-rotated first.
    """
    decay = math.exp(-dt / tau)
    c = 2.0 * g_i * tau * (1.0 - decay)
    a_rr = hist[e, base] * decay
    a_zz = hist[e, base + 1] * decay
    a_rz = hist[e, base + 3] * decay
    rot = 2.0 * wdt * a_rz
    n_rr = a_rr + rot + c * d_rr
    n_zz = a_zz - rot + c * d_zz
    n_tt = hist[e, base + 2] * decay + c * d_tt
    n_rz = a_rz + wdt * (a_zz - a_rr) + c * d_rz
    hist[e, base] = n_rr
    hist[e, base + 1] = n_zz
    hist[e, base + 2] = n_tt
    hist[e, base + 3] = n_rz
    return n_rr, n_zz, n_tt, n_rz


@_jit_inline
def _cs_factor(c, p, eps_dot):
    """Cowper-Symonds factor ``1 + (eps_dot/C)^(1/P)`` [L: Cowper & Symonds 1957]; 1 if off."""
    if c <= 0.0 or eps_dot <= 0.0:
        return 1.0
    return 1.0 + (eps_dot / c) ** (1.0 / p)


@_jit_inline
def material_update(mt, m, e, d_rr, d_zz, d_tt, d_rz, wdt, dt, jac, stress, hist):
    """Update element e (material row m) to the new step; returns ``(p, M, eta, M_hg)``.

    d_* are the deformation-rate components (tensor shear d_rz), ``wdt = W_rz dt`` the spin
    increment, ``jac = V/V0``. Writes ``stress[e, 0:4]`` (Cauchy rr, zz, tt, rz, no q).
    """
    tr3 = (d_rr + d_zz + d_tt) / 3.0
    return material_update_pre(
        mt, m, e, d_rr - tr3, d_zz - tr3, d_tt - tr3, d_rz, wdt, dt, jac, 1.0 / jac,
        mt[m, C_K] / jac, stress, hist,
    )  # fmt: skip


@_jit_inline
def material_update_pre(
    mt, m, e, e_rr, e_zz, e_tt, d_rz, wdt, dt, jac, inv_jac, k_over_jac, stress, hist
):
    """``material_update`` from quantities the tissue kernel computes for a block of elements
    at once (vectorised): the deviatoric rate ``e_* = d_* - tr(D)/3``, ``inv_jac = 1/J`` and
    ``k_over_jac = K/J`` (K the row's C_K). Same arithmetic, bit for bit."""
    model = int(mt[m, C_MODEL])
    eta = mt[m, C_ETA]
    if model == ELASTIC:
        stiff = 1.0 + mt[m, C_STIFFENING]
        g = mt[m, C_G] * stiff
        p = mt[m, C_K] * (inv_jac - 1.0)
        s_rr, s_zz, s_tt, s_rz = _rotate_add(
            hist, e, H_SEL, wdt, 2.0 * g * dt, e_rr, e_zz, e_tt, d_rz
        )
        g_inst = g
        c_cs = mt[m, C_CS_C]
        if c_cs > 0.0:
            rate = math.sqrt(
                2.0 / 3.0 * (e_rr * e_rr + e_zz * e_zz + e_tt * e_tt + 2.0 * d_rz * d_rz)
            )
            fac = _cs_factor(c_cs, mt[m, C_CS_P], rate)
            s_rr *= fac
            s_zz *= fac
            s_tt *= fac
            s_rz *= fac
            g_inst *= fac
        g1 = mt[m, C_PRONY_G1]
        if g1 > 0.0:
            g1 *= stiff
            h_rr, h_zz, h_tt, h_rz = _maxwell(
                hist, e, H_PRONY1, g1, mt[m, C_PRONY_TAU1], wdt, dt, e_rr, e_zz, e_tt, d_rz
            )
            s_rr += h_rr
            s_zz += h_zz
            s_tt += h_tt
            s_rz += h_rz
            g_inst += g1
        g2 = mt[m, C_PRONY_G2]
        if g2 > 0.0:
            g2 *= stiff
            h_rr, h_zz, h_tt, h_rz = _maxwell(
                hist, e, H_PRONY2, g2, mt[m, C_PRONY_TAU2], wdt, dt, e_rr, e_zz, e_tt, d_rz
            )
            s_rr += h_rr
            s_zz += h_zz
            s_tt += h_tt
            s_rz += h_rz
            g_inst += g2
        k_t = k_over_jac
    elif model == BONE or model == CARTILAGE:
        p, k_t, g_inst, s_rr, s_zz, s_tt, s_rz = _j2_damage(
            mt, m, e, e_rr, e_zz, e_tt, d_rz, wdt, dt, inv_jac, k_over_jac, hist
        )
        eta = 0.0
    elif model == LUNG or model == HEART:
        mu = 1.0 - jac
        mu_max = mt[m, C_MU_MAX_EFF]
        k0 = mt[m, C_K] * (1.0 + mt[m, C_STIFFENING])
        if model == HEART:
            k0 *= mt[m, C_CURVE_SCALE]
        p, dpdmu = locking_pressure(k0, mu, mu_max)
        if model == HEART:
            # foam-like hysteretic unloading below the peak compression [A, *MAT_057 form]
            peak = hist[e, H_MU_PEAK]
            if mu >= peak:
                hist[e, H_MU_PEAK] = mu
            elif mu > 0.0:
                hu = mt[m, C_HU]
                p *= 1.0 - (1.0 - hu) * (1.0 - (mu / peak) ** mt[m, C_SHAPE])
        g = mt[m, C_G]
        s_rr, s_zz, s_tt, s_rz = _rotate_add(
            hist, e, H_SEL, wdt, 2.0 * g * dt, e_rr, e_zz, e_tt, d_rz
        )
        k_t = jac * dpdmu
        g_inst = g
    else:
        p = math.nan
        k_t = math.nan
        g_inst = math.nan
        s_rr = s_zz = s_tt = s_rz = math.nan
    if eta > 0.0:
        c = 2.0 * eta
        s_rr += c * e_rr
        s_zz += c * e_zz
        s_tt += c * e_tt
        s_rz += c * d_rz
    stress[e, 0] = s_rr - p
    stress[e, 1] = s_zz - p
    stress[e, 2] = s_tt - p
    stress[e, 3] = s_rz
    m_wave = k_t + 4.0 / 3.0 * g_inst
    m_hg = mt[m, C_HG_SCALE] * (2.0 * g_inst + mt[m, C_HG_BULK] * k_t)
    return p, m_wave, eta, m_hg


@_jit_inline
def _j2_damage(mt, m, e, e_rr, e_zz, e_tt, d_rz, wdt, dt, inv_jac, k_over_jac, hist):
    """J2 radial return with linear hardening, Cowper-Symonds and Lemaitre damage.

    Trial effective deviator ``s* = s_n + 2 G D' dt``; yield ``sy = (sy0 + H eps_p) R(eps_dot)``,
    ``R = 1 + (eps_dot/C)^(1/P)`` on the equivalent total deviatoric rate (LS-DYNA *MAT_024
    VP = 0 form); ``d eps_p = (q* - sy)/(3G + H R)`` [L: Simo & Hughes 1998, 3.3].
    Lemaitre damage [L: Lemaitre, J Eng Mater Technol 107 (1985) 83]: for eps_p > eps_D,
    ``dD = (Y/S)^s d eps_p``, ``Y = q^2 R_nu / (2E)``, ``R_nu = 2/3 (1+nu) + 3 (1-2nu)(sH/q)^2``
    (q, sH of the effective stress). Cauchy stress ``s = (1-D) s_eff``; pressure is reduced by
    (1-D) in tension only (cracks close in compression) [A]. At D >= D_c the element has failed:
    no deviatoric stress and no tension. ``inv_jac = 1/J``, ``k_over_jac = K/J``. Returns
    ``(p, K_t, G_inst, s_rr, s_zz, s_tt, s_rz)``.
    """
    k = mt[m, C_K]
    g = mt[m, C_G]
    p_eff = k * (inv_jac - 1.0)
    k_t = k_over_jac
    dmg = hist[e, H_DAMAGE]
    dcrit = mt[m, C_DAMAGE_CRITICAL]
    if dmg >= dcrit:
        return max(p_eff, 0.0), k_t, 0.0, 0.0, 0.0, 0.0, 0.0
    s_rr, s_zz, s_tt, s_rz = _rotate_add(hist, e, H_SEL, wdt, 2.0 * g * dt, e_rr, e_zz, e_tt, d_rz)
    sy0 = mt[m, C_YIELD]
    if sy0 > 0.0:
        q_trial = math.sqrt(1.5 * (s_rr * s_rr + s_zz * s_zz + s_tt * s_tt + 2.0 * s_rz * s_rz))
        hmod = mt[m, C_HARDENING]
        eps_p = hist[e, H_EPS_P]
        rate = math.sqrt(2.0 / 3.0 * (e_rr * e_rr + e_zz * e_zz + e_tt * e_tt + 2.0 * d_rz * d_rz))
        fac = _cs_factor(mt[m, C_CS_C], mt[m, C_CS_P], rate)
        sy = (sy0 + hmod * eps_p) * fac
        if q_trial > sy:
            dep = (q_trial - sy) / (3.0 * g + hmod * fac)
            eps_p += dep
            sy_new = sy + hmod * fac * dep
            scale = sy_new / q_trial
            s_rr *= scale
            s_zz *= scale
            s_tt *= scale
            s_rz *= scale
            hist[e, H_SEL] = s_rr
            hist[e, H_SEL + 1] = s_zz
            hist[e, H_SEL + 2] = s_tt
            hist[e, H_SEL + 3] = s_rz
            hist[e, H_EPS_P] = eps_p
            s_dam = mt[m, C_DAMAGE_S]
            if s_dam > 0.0 and eps_p > mt[m, C_DAMAGE_THRESHOLD]:
                nu = mt[m, C_NU]
                tri = -p_eff / sy_new
                r_nu = 2.0 / 3.0 * (1.0 + nu) + 3.0 * (1.0 - 2.0 * nu) * tri * tri
                y = sy_new * sy_new * r_nu / (2.0 * mt[m, C_E])
                dmg += (y / s_dam) ** mt[m, C_DAMAGE_EXP] * dep
                if dmg >= dcrit:
                    dmg = dcrit
                hist[e, H_DAMAGE] = dmg
                if dmg >= dcrit:
                    return max(p_eff, 0.0), k_t, 0.0, 0.0, 0.0, 0.0, 0.0
    keep = 1.0 - dmg
    p = p_eff if p_eff >= 0.0 else keep * p_eff
    return p, k_t, g, keep * s_rr, keep * s_zz, keep * s_tt, keep * s_rz
