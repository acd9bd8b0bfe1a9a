"""Backing laminate and struck tile: axisymmetric fibre-network membrane with Mindlin bending.

PHYSICS.md 2.2. Nodes i = 0..n-1 at reference radius ``r0[i]`` (``r0[0] = 0``) carry the
translation ``X[i] = (R, W)`` (R radial, W along the shot line, into the body) and the rotation
``psi[i]`` of the shell director. Segment e joins nodes e and e+1. All forces, moments, masses
and energies are per radian.

Kinematics (total Lagrangian on segments, large rotations; not von Karman):
- meridional stretch from the current chord, ``eps_s = L/L0 - 1`` (Biot strain);
- hoop strain from the current mid radius, ``eps_t = R_mid/R_mid0 - 1``;
- chord rotation ``beta = phi - phi0``, ``phi = atan2(dW, dR)``;
- Mindlin shear strain, one-point (reduced) integration at the segment middle,
  ``gamma = beta - (psi_i + psi_j)/2`` [L: Hughes, The Finite Element Method (1987) 5.5;
  reduced integration removes shear locking, so the stable step scales with dr, not dr^2];
- bending curvatures ``kappa_s = (psi_j - psi_i)/L0``,
  ``kappa_t = cos(phi0) (psi_i + psi_j)/(2 R_mid0)`` (axisymmetric Mindlin plate / shallow
  shell: ``kappa_r = dpsi/dr``, ``kappa_theta = psi/r`` [L: Reddy, Theory and Analysis of
  Elastic Plates and Shells (2007) ch. 5]); curvatures are linear in psi [A]: bending carries
  little of the load once the membrane is stretched.

Constitutive law per segment (resultants per unit reference length):
- membrane, in each of the two directions, uncoupled (cross-ply fibre networks show
  near-zero in-plane Poisson coupling [A]); ``E_m`` is the cross-ply's circumferential
  compliance average (``solver.plate_mesh.effective_membrane_modulus``):
  tension ``N = E_m (1 - d) h (eps - eps_slip)``; compression elastic at the undamaged
  ``E_m h`` with no slip (draw-in is pulled by tension, pulled-in fibres are not pushed back,
  broken fibres still bear on each other; it also keeps segments from collapsing) [A];
- draw-in slip ``eps_slip``: rate-independent frictional plasticity in tension, flow resultant
  ``(sigma_slip + H eps_slip)(1 - d) h`` (return mapping; H = 0 is perfectly plastic),
  irreversible: the permanent set;
- hoop tension-only: a compressive hoop resultant is set to zero (fibres wrinkle);
- tensile ply failure: history ``e_max`` of the largest elastic fibre strain
  ``max(eps_s - slip_s, eps_t - slip_t)`` after the slip update (the fibre strain of any in-plane
  direction lies between the two principal values); damage ``d = clamp((e_max/e_f - 1)/soften,
  0, 1)`` grows irreversibly from the failure strain ``e_f`` and scales the tensile stiffness
  and flow resultant (broken plies carry neither). Slip caps the elastic strain at
  ``sigma_slip/E_m``, so plies break only where friction (or hardening) is high enough: draw-in
  and fibre failure compete, as in real back faces [L: Russell et al. IJIE 60 (2013) 1];
- bending ``M_s = D (kappa_s + nu kappa_t)``, ``M_t = D (kappa_t + nu kappa_s)``,
  ``D = f_b b_e E_b h^3 / (12 (1 - nu^2))`` with the per-segment multiplier ``b_e`` (column
  S_BEND, 1 unless the ``laminate_delamination`` effect lowers it) and the bending factor
  ``f_b = f_res + (1 - f_res)(1 - d_s)``: the intact stack's (1) until interlaminar shear
  damage ``d_s = clamp((tau_max/tau_s - 1)/soften, 0, 1)`` takes it to the delaminated
  sub-laminates' ``f_res``, irreversibly; ``tau = 3/2 Q/h`` is the peak of the parabolic
  transverse shear stress of the laminate's own share [L: Timoshenko & Gere, Mechanics of
  Materials; interlaminar shear strength of UHMWPE laminates: Attwood et al. IJSS 71 (2015)
  141]; ply failure does not change D [A];
- shear ``Q = kappa G13 h gamma``;
- the struck tile (columns S_TILE_*, ``kernels.tile`` keeps its crack state): over the tile's
  equal-area radius an isotropic Mindlin plate on the same nodes, about its own mid-plane (the
  soft adhesive transmits no composite action [A]), of load-bearing thickness ``h_t``:
  ``N += E' h_t (eps_s + nu_t eps_t)`` (and hoop alike), ``M += D_t (kappa_s + nu_t kappa_t)``,
  ``Q += kappa G_t h_t gamma``, ``E' = E_t/(1 - nu_t^2)``, ``D_t = E' h_t^3/12``; where radial
  cracks have passed, no hoop tension, no hoop moment and no Poisson coupling [A]. A segment the
  tile's edge, the cone's base or the radial front crosses takes each part by the fraction of
  its length it covers (so the fronts move smoothly, not a segment at a time).

Nodal forces follow from the virtual work per radian
``dU = A0 (N_s deps_s + N_t deps_t + M_s dkappa_s + M_t dkappa_t + Q dgamma)``, ``A0 = R_mid0 L0``,
so they are exactly consistent with the energy booked. Energy increments by the trapezoidal
rule: stress work minus slip dissipation into ``ledger[INTERNAL]``, slip dissipation
``N d(eps_slip)`` into ``ledger[DRAWIN_FRICTION]``.
"""

import math

import numba
import numpy as np

from solver.kernels.ledger import DRAWIN_FRICTION, INTERNAL

# --- parameter vector ``params`` (float64, length N_PLATE_PARAMS) -------------------------------
P_H = 0  # laminate thickness h (m)
P_RHO = 1  # laminate density (kg/m3)
P_E_MEM = 2  # effective axisymmetric membrane modulus E_m (Pa)
P_E_BEND = 3  # bending modulus E_b before the bending factor (Pa)
P_NU_BEND = 4  # Poisson ratio of the bending law (1)
P_BEND_FACTOR = 5  # bending-stiffness factor f_b (1)
P_G13 = 6  # through-thickness shear modulus (Pa)
P_KAPPA = 7  # shear correction factor (1)
P_SLIP_STRESS = 8  # draw-in slip flow stress (Pa)
P_FAIL_STRAIN = 9  # tensile ply-failure elastic fibre strain e_f (1)
P_FAIL_SOFTEN = 10  # strain band of progressive failure, as a fraction of e_f (1)
P_HOOP_TENSION_ONLY = 11  # 1.0: hoop tension-only (wrinkling); 0.0: hoop also in compression
P_SLIP_HARDENING = 12  # linear hardening modulus H of the draw-in slip (Pa per unit slip)
P_BEND_RESIDUAL = 13  # bending factor of the fully delaminated stack, f_res (1)
P_DELAM_STRENGTH = 14  # interlaminar shear strength tau_s (Pa); 1e30: no delamination
P_DELAM_SOFTEN = 15  # stress band of progressive delamination, as a fraction of tau_s (1)
P_TILE_E = 16  # struck tile's Young's modulus (Pa); 0: no tile layer
P_TILE_NU = 17  # struck tile's Poisson ratio (1)
P_TILE_G = 18  # struck tile's shear modulus (Pa)
N_PLATE_PARAMS = 19

# --- per-segment state ``seg_state`` (float64, shape (n-1, N_SEG_STATE)) ------------------------
S_L0 = 0  # reference segment length (m), constant
S_RM0 = 1  # reference mid radius (m), constant
S_PHI0 = 2  # reference chord angle atan2(dW0, dR0) (rad), constant
S_MU = 3  # translational areal mass of the segment incl. added ceramic (kg/m2), constant
S_EPS_S = 4  # meridional Biot strain (1)
S_EPS_T = 5  # hoop strain (1)
S_SLIP_S = 6  # meridional draw-in slip strain: permanent set (1)
S_SLIP_T = 7  # hoop draw-in slip strain: permanent set (1)
S_N_S = 8  # meridional membrane resultant (N/m)
S_N_T = 9  # hoop membrane resultant (N/m), >= 0 when tension-only
S_KAP_S = 10  # meridional curvature (1/m)
S_KAP_T = 11  # hoop curvature (1/m)
S_GAM = 12  # transverse shear strain (1)
S_M_S = 13  # meridional bending moment (N m/m)
S_M_T = 14  # hoop bending moment (N m/m)
S_Q = 15  # transverse shear resultant (N/m)
S_EMAX = 16  # largest elastic fibre strain reached (1), history of ply failure
S_DMG = 17  # ply-failure damage d in [0, 1], irreversible: the failure map
S_BEND = 18  # per-segment bending-stiffness multiplier b_e (1), 1 unless delamination
S_TAU_MAX = 19  # largest interlaminar shear stress reached (Pa), history of delamination
S_DELAM = 20  # interlaminar shear damage d_s in [0, 1], irreversible
S_TILE_H = 21  # the tile's ligament thickness under the comminuted cone (m), only falls
S_TILE_HOOP = 22  # fraction of the segment whose tile hoop is intact (radial cracks), only falls
S_TILE_H0 = 23  # the tile's intact thickness (m), constant; 0 off the tile
S_ROT_MU = 24  # rotary inertia per unit area, laminate and tile (kg), constant
S_TILE_COVER = 25  # fraction of the segment's length on the struck tile, constant
S_TILE_CONE = 26  # fraction of the segment's length inside the cone, only grows
N_SEG_STATE = 27

# --- per-segment output ``seg_out`` (float64, shape (n-1, N_SEG_OUT)) --------------------------
O_EPS_S = 0  # meridional strain (1)
O_EPS_T = 1  # hoop strain (1)
O_EPS_FIBRE = 2  # elastic fibre strain max(eps - slip) (1)
O_SLIP_S = 3  # meridional slip strain (1)
O_SLIP_T = 4  # hoop slip strain (1)
O_N_S = 5  # meridional resultant (N/m)
O_N_T = 6  # hoop resultant (N/m)
O_M_S = 7  # meridional moment (N m/m)
O_M_T = 8  # hoop moment (N m/m)
O_Q = 9  # shear resultant (N/m)
O_DMG = 10  # ply-failure damage (1)
O_EPS_DOT_S = 11  # meridional strain rate at n+1/2 from v (1/s)
O_DELAM = 12  # interlaminar shear damage (1)
O_TILE_H = 13  # load-bearing tile thickness (m)
N_SEG_OUT = 14


@numba.njit(cache=True, nogil=True)
def _membrane_1d(eps, slip, e_h, keep, n_flow, h_h, compression):
    """Membrane resultant in one direction by return mapping; returns (N, slip_new).

    Tension (``eps > slip``): ``N = keep E h (eps - slip)``, draw-in slip when N reaches the
    flow resultant ``keep (sigma_slip + H slip) h`` (linear hardening H on the slip, which only
    grows). Compression: elastic at the undamaged ``E h``, no slip (draw-in is driven by
    tension; pulled-in fibres are not pushed back, and broken fibres still bear on each other)
    [A]; zero if ``compression`` is False (hoop wrinkling). ``e_h`` = E h, ``n_flow`` =
    sigma_slip h, ``h_h`` = H h.
    """
    el = eps - slip
    if el <= 0.0:
        if compression:
            return e_h * el, slip
        return 0.0, slip
    if keep <= 0.0:
        return 0.0, slip
    n_trial = keep * e_h * el
    flow = keep * (n_flow + h_h * max(slip, 0.0))
    if n_trial > flow:
        d_slip = (n_trial - flow) / (keep * (e_h + h_h))
        return flow + keep * h_h * d_slip, slip + d_slip
    return n_trial, slip


@numba.njit(cache=True, nogil=True)
def _max_eig_2x2(a11, a12, a22):
    """Largest eigenvalue of a symmetric 2 x 2 matrix."""
    half_tr = 0.5 * (a11 + a22)
    disc = 0.25 * (a11 - a22) ** 2 + a12 * a12
    return half_tr + math.sqrt(disc)


@numba.njit(cache=True, nogil=True)
def plate_forces(r0, X, psi, v, vpsi, seg_state, params, dt, f, m_psi, ledger, seg_out):
    """Update the laminate's segments to step n+1 and ADD internal forces and moments.

    Arguments (per radian throughout): ``r0`` (n,) reference radii (m); ``X`` (n, 2) current
    (R, W) at n+1 (m); ``psi`` (n,) director rotations at n+1 (rad); ``v`` (n, 2) and ``vpsi`` (n,)
    velocities at n+1/2 (``v`` gives the strain rate output; ``vpsi`` and ``dt`` are reserved for
    rate-dependent laminate effects); ``seg_state`` (n-1, N_SEG_STATE) updated in place;
    ``params`` (N_PLATE_PARAMS,); ``f`` (n, 2) and ``m_psi`` (n,) receive the internal forces
    (N/rad) and moments (N m/rad); ``ledger`` (N_SLOTS,) receives work in J/rad;
    ``seg_out`` (n-1, N_SEG_OUT) is overwritten.

    Returns the stable time step (s) for the next step, before TSSFAC: ``2/omega_max`` with
    ``omega_max`` bounded per segment (element eigenvalue bound with the segment's row-sum
    lumped mass shares, ``A_i = L0 (2 r_i + r_j)/6``) from the meridional, hoop, transverse
    shear (incl. tension's geometric stiffness) and bending/rotary modes
    [L: Belytschko, Liu & Moran, Nonlinear Finite Elements (2000) 6.3, element eigenvalue bound].
    """
    n = X.shape[0]
    h = params[P_H]
    rho = params[P_RHO]
    e_mem = params[P_E_MEM]
    nu = params[P_NU_BEND]
    d_plate = params[P_BEND_FACTOR] * params[P_E_BEND] * h * h * h / (12.0 * (1.0 - nu * nu))
    kgh = params[P_KAPPA] * params[P_G13] * h
    f_res = params[P_BEND_RESIDUAL]
    tau_s = params[P_DELAM_STRENGTH]
    delam_soften = params[P_DELAM_SOFTEN]
    tile_nu = params[P_TILE_NU]
    tile_e = params[P_TILE_E] / (1.0 - tile_nu * tile_nu)  # plane-stress modulus
    tile_kg = params[P_KAPPA] * params[P_TILE_G]
    sig_slip = params[P_SLIP_STRESS]
    h_slip = params[P_SLIP_HARDENING] * h
    e_f = params[P_FAIL_STRAIN]
    soften = params[P_FAIL_SOFTEN]
    compress_hoop = params[P_HOOP_TENSION_ONLY] < 0.5
    w_int = 0.0
    w_slip = 0.0
    omega2_max = 0.0
    for e in range(n - 1):
        i = e
        j = e + 1
        s = seg_state[e]
        l0 = s[S_L0]
        rm0 = s[S_RM0]
        phi0 = s[S_PHI0]
        a0 = rm0 * l0
        d_r = X[j, 0] - X[i, 0]
        d_w = X[j, 1] - X[i, 1]
        length = math.sqrt(d_r * d_r + d_w * d_w)
        if length < 1e-12 * l0:
            length = 1e-12 * l0
        n_r = d_r / length
        n_w = d_w / length
        beta = math.atan2(d_w, d_r) - phi0
        if beta > math.pi:
            beta -= 2.0 * math.pi
        elif beta < -math.pi:
            beta += 2.0 * math.pi
        rm = 0.5 * (X[i, 0] + X[j, 0])
        eps_s = length / l0 - 1.0
        eps_t = rm / rm0 - 1.0

        keep = 1.0 - s[S_DMG]
        e_h = e_mem * h
        n_flow = sig_slip * h
        n_s, slip_s = _membrane_1d(eps_s, s[S_SLIP_S], e_h, keep, n_flow, h_slip, True)
        n_t, slip_t = _membrane_1d(eps_t, s[S_SLIP_T], e_h, keep, n_flow, h_slip, compress_hoop)
        # ply failure: irreversible damage from the largest elastic fibre strain after slip
        # (slip caps it at sigma_slip/E_m, so plies break only where friction is high enough)
        e_fib = max(eps_s - slip_s, eps_t - slip_t)
        if e_fib > s[S_EMAX]:
            s[S_EMAX] = e_fib
            dmg = min((e_fib / e_f - 1.0) / soften, 1.0)
            if dmg > s[S_DMG]:
                s[S_DMG] = dmg
                scale = (1.0 - dmg) / keep if keep > 0.0 else 0.0
                if n_s > 0.0:
                    n_s *= scale
                if n_t > 0.0:
                    n_t *= scale

        n_lam_s = n_s
        n_lam_t = n_t
        cphi0 = math.cos(phi0)
        kap_s = (psi[j] - psi[i]) / l0
        kap_t = cphi0 * 0.5 * (psi[i] + psi[j]) / rm0
        gam = beta - 0.5 * (psi[i] + psi[j])
        # interlaminar shear damage from the peak shear stress 3/2 Q/h of the laminate's own
        # share; the bending factor falls from the intact stack's to the delaminated one's
        tau = 1.5 * kgh * abs(gam) / h
        if tau > s[S_TAU_MAX]:
            s[S_TAU_MAX] = tau
            d_s = min(max((tau / tau_s - 1.0) / delam_soften, 0.0), 1.0)
            if d_s > s[S_DELAM]:
                s[S_DELAM] = d_s
        f_b = f_res + (1.0 - f_res) * (1.0 - s[S_DELAM])
        d_e = d_plate * f_b * s[S_BEND]
        m_s = d_e * (kap_s + nu * kap_t)
        m_t = d_e * (kap_t + nu * kap_s)
        q = kgh * gam
        # the struck tile: an isotropic Mindlin plate on the same nodes (its own mid-plane,
        # no composite action through the soft adhesive); radial cracks cut its hoop
        # tension and hoop moment, the cone's comminution its thickness
        e_ht = 0.0
        kg_ht = 0.0
        h_t = 0.0
        cover = s[S_TILE_COVER]
        if cover > 0.0:
            # the segment's tile: its intact part (thickness h0) and its part inside the cone
            # (the ligament), each by the fraction of the segment it covers
            h0 = s[S_TILE_H0]
            h_l = s[S_TILE_H]
            in_cone = min(s[S_TILE_CONE], cover)
            w0 = cover - in_cone
            h_t = w0 * h0 + in_cone * h_l
            e_ht = tile_e * h_t
            kg_ht = tile_kg * h_t
            d_t = tile_e * (w0 * h0 * h0 * h0 + in_cone * h_l * h_l * h_l) / 12.0
            hoop = s[S_TILE_HOOP]
            n_s += e_ht * (eps_s + hoop * tile_nu * eps_t)
            n_t += e_ht * (hoop * (eps_t + tile_nu * eps_s) + (1.0 - hoop) * min(eps_t, 0.0))
            m_s += d_t * (kap_s + hoop * tile_nu * kap_t)
            m_t += d_t * hoop * (kap_t + tile_nu * kap_s)
            q += kg_ht * gam
            d_e += d_t

        # energy: trapezoidal stress work, slip dissipation at the flow resultant
        dw = a0 * (
            0.5 * (s[S_N_S] + n_s) * (eps_s - s[S_EPS_S])
            + 0.5 * (s[S_N_T] + n_t) * (eps_t - s[S_EPS_T])
            + 0.5 * (s[S_M_S] + m_s) * (kap_s - s[S_KAP_S])
            + 0.5 * (s[S_M_T] + m_t) * (kap_t - s[S_KAP_T])
            + 0.5 * (s[S_Q] + q) * (gam - s[S_GAM])
        )
        dslip = a0 * (n_lam_s * (slip_s - s[S_SLIP_S]) + n_lam_t * (slip_t - s[S_SLIP_T]))
        w_int += dw - dslip
        w_slip += dslip

        s[S_EPS_S] = eps_s
        s[S_EPS_T] = eps_t
        s[S_SLIP_S] = slip_s
        s[S_SLIP_T] = slip_t
        s[S_N_S] = n_s
        s[S_N_T] = n_t
        s[S_KAP_S] = kap_s
        s[S_KAP_T] = kap_t
        s[S_GAM] = gam
        s[S_M_S] = m_s
        s[S_M_T] = m_t
        s[S_Q] = q

        # forces = -dU/dX, moments = -dU/dpsi
        fm = rm0 * n_s  # A0 N_s / L0
        f[i, 0] += fm * n_r
        f[i, 1] += fm * n_w
        f[j, 0] -= fm * n_r
        f[j, 1] -= fm * n_w
        fh = 0.5 * l0 * n_t  # A0 N_t / (2 rm0)
        f[i, 0] -= fh
        f[j, 0] -= fh
        fq = a0 * q / length  # shear through the chord rotation: dphi/dX_j = (-n_w, n_r)/L
        f[i, 0] -= fq * n_w
        f[i, 1] += fq * n_r
        f[j, 0] += fq * n_w
        f[j, 1] -= fq * n_r
        m_psi[i] += 0.5 * a0 * q + a0 * (m_s / l0 - m_t * cphi0 * 0.5 / rm0)
        m_psi[j] += 0.5 * a0 * q - a0 * (m_s / l0 + m_t * cphi0 * 0.5 / rm0)

        # output
        o = seg_out[e]
        o[O_EPS_S] = eps_s
        o[O_EPS_T] = eps_t
        o[O_EPS_FIBRE] = max(eps_s - slip_s, eps_t - slip_t)
        o[O_SLIP_S] = slip_s
        o[O_SLIP_T] = slip_t
        o[O_N_S] = n_s
        o[O_N_T] = n_t
        o[O_M_S] = m_s
        o[O_M_T] = m_t
        o[O_Q] = q
        o[O_DMG] = s[S_DMG]
        o[O_EPS_DOT_S] = (n_r * (v[j, 0] - v[i, 0]) + n_w * (v[j, 1] - v[i, 1])) / l0
        o[O_DELAM] = s[S_DELAM]
        o[O_TILE_H] = h_t

        # stable step: element eigenvalue bound with row-sum lumped mass shares
        a_i = l0 * (2.0 * r0[i] + r0[j]) / 6.0
        a_j = l0 * (r0[i] + 2.0 * r0[j]) / 6.0
        mu = s[S_MU]
        rot_mass = s[S_ROT_MU] if s[S_ROT_MU] > 0.0 else rho * h * h * h / 12.0
        im_i = 1.0 / (mu * a_i)
        im_j = 1.0 / (mu * a_j)
        # the axis node has u_r = 0 and psi = 0 (symmetry): no radial or rotary mode there
        im_ir = 0.0 if r0[i] == 0.0 else im_i
        im_jr = 0.0 if r0[j] == 0.0 else im_j
        ip_i = 0.0 if r0[i] == 0.0 else 1.0 / (rot_mass * a_i)
        ip_j = 0.0 if r0[j] == 0.0 else 1.0 / (rot_mass * a_j)
        t_r = -n_w
        t_w = n_r
        along = n_r * n_r * (im_ir + im_jr) + n_w * n_w * (im_i + im_j)
        across = t_r * t_r * (im_ir + im_jr) + t_w * t_w * (im_i + im_j)
        e_hs = e_h + e_ht
        kgh_s = kgh + kg_ht
        om_mer = a0 * e_hs / (l0 * l0) * along
        om_hoop = a0 * e_hs / (4.0 * rm0 * rm0) * (im_ir + im_jr)
        om_shear = a0 * kgh_s * (across / (length * length) + 0.25 * (ip_i + ip_j))
        om_geo = rm0 * max(n_s, 0.0) / length * across
        # bending: K = A0 B^T C B on (psi_i, psi_j), B rows (-1/L0, 1/L0), (c/2rm0, c/2rm0)
        b2 = cphi0 * 0.5 / rm0
        c11 = 1.0 / (l0 * l0) + b2 * b2 - 2.0 * nu * b2 / l0
        c22 = 1.0 / (l0 * l0) + b2 * b2 + 2.0 * nu * b2 / l0
        c12 = -1.0 / (l0 * l0) + b2 * b2
        om_bend = a0 * d_e * _max_eig_2x2(c11 * ip_i, c12 * math.sqrt(ip_i * ip_j), c22 * ip_j)
        omega2 = max(om_mer, om_shear + om_geo + om_bend) + om_hoop
        if omega2 > omega2_max:
            omega2_max = omega2
    ledger[INTERNAL] += w_int
    ledger[DRAWIN_FRICTION] += w_slip
    if omega2_max <= 0.0:
        return np.inf
    return 2.0 / math.sqrt(omega2_max)
