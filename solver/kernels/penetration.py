"""Eroding projectile against the ceramic strike face, with dwell, and the comminuted conoid.

PHYSICS.md 2.1. The bullet is a Tate-Alekseevskii eroding rod [L: Tate, J Mech Phys Solids 15
(1967) 387; Alekseevskii 1966; Segletes & Walters, IJIE 28 (2003) 363]:

    L dV/dt = -Y_p/rho_p,    1/2 rho_p (V - U)^2 + Y_p = 1/2 rho_t U^2 + R_t,    dL/dt = -(V - U),

with V the rod's velocity and U the penetration velocity, both relative to the moving target
(the plate centre: ``V_rel = V - v_target``). Regimes, per step:
- dwell (``1/2 rho_p V_rel^2 + Y_p <= R_t``): U = 0, the rod erodes at its face against a
  ceramic that does not give way; interface pressure ``p = Y_p + c_f rho_p V_rel^2``;
- penetration: U from the quadratic, ``p = Y_p + c_f rho_p (V_rel - U)^2``
  (= ``R_t + 1/2 rho_t U^2`` at c_f = 1/2);
- rigid penetration (``Y_p >= R_t + 1/2 rho_t V_rel^2``, only if Y_p > R_t): U = V_rel, no
  erosion, ``rho_p L dV/dt = -p``.
Depth into the ceramic is limited by its thickness h_c: once the nose reaches the backing the
rod is taken to dwell on it (U = 0; the backing is not perforated, the paper's insert stopped
the round and the laminate has no hole model) [A].

Erosion stops when the rod has eroded to its minimum length L_min or when ``V_rel <= v_stop``.
The residual rod then rides on the target as a rigid mass by a momentum-conserving plastic
impulse each step [A]: ``J = max(0, V_rel) m_rod m_t/(m_rod + m_t)``, rod ``V -= J/m_rod``,
force on the target ``J/dt`` (push only, so a faster target leaves the rod behind). ``m_t`` is
the target mass the driver says moves with the impact point (e.g. the plate and ceramic inside
the conoid, ``target_mass_within``), and the target's velocity is then the one that mass moves
with: the driver passes the conoid's load-weighted mean velocity (``conoid_mean_velocity``),
not the plate centre node's, which is light (mass ~ r dr) and rings [A].

Force on the target (N, total, not per radian): ``A_p p`` with the interface pressure
``p = Y_p + c_f rho_p (V_rel - U)^2`` (eroding regimes) or ``R_t + 1/2 rho_t V_rel^2`` (rigid).
``c_f = 1/2`` is Tate's Bernoulli interface pressure (default, = ``R_t + 1/2 rho_t U^2`` while
penetrating). Tate's rod does not conserve momentum: with ``c_f = 1/2`` the eroded material
takes ``1/2 rho_p A (V-U)^2`` of momentum flux away. ``c_f = 1`` is the momentum-consistent
choice if the eroded material leaves with the interface's velocity (it splashes sideways over
the face): then rod momentum lost = impulse on the target [A, a calibration switch between
the two].

Ledger (per radian, like every
axisymmetric subsystem: divide by 2 pi): ``ERODED += (KE_rod lost - work on target)/2 pi``, the
work on the target by the trapezoidal rule ``1/2 (F_n + F_n+1) v_target dt``. The projectile's
kinetic energy (``projectile_kinetic_energy``, J/rad) belongs to the driver's KINETIC; the
projectile force's work must not also be booked as EXTERNAL.

Conoid [L: Florence 1969 AMMRC CR-69-15; Woodward IJIE 9 (1990) 455]: final base radius
``a = a_p + h_c tan(theta)``; its crack front runs down the cone's generatrix at
``c_crack`` [A], so ``a(t) = a_p + tan(theta) min(h_c, c_crack t cos(theta))``. The load spreads
as a uniform pressure over r <= a(t) on the backing (``conoid_load``).
"""

import math

import numba
import numpy as np

from solver.kernels.ledger import ERODED

# --- state vector (float64, length N_PEN_STATE) -------------------------------------------------
PS_V = 0  # rod (tail) velocity, lab frame, + into the body (m/s)
PS_L = 1  # current rod length (m)
PS_DEPTH = 2  # penetration depth into the ceramic (m)
PS_U = 3  # penetration velocity relative to the target (m/s)
PS_PHASE = 4  # regime: PH_DWELL, PH_PENETRATE, PH_RIGID, PH_BACKING, PH_RIDING
PS_T = 5  # time since first contact (s)
PS_FORCE = 6  # force on the target returned by the last step (N)
PS_PRESSURE = 7  # interface pressure (Pa)
PS_WORK = 8  # cumulative work done on the target (J, total)
PS_MASS = 9  # current rod mass rho_p A_p L (kg)
N_PEN_STATE = 10

PH_DWELL = 0.0
PH_PENETRATE = 1.0
PH_RIGID = 2.0
PH_BACKING = 3.0  # nose at the backing: dwell on it
PH_RIDING = 4.0  # erosion over: residual rod rides on the target

# --- parameter vector (float64, length N_PEN_PARAMS) ---------------------------------------------
PQ_RHO_P = 0  # rod density (kg/m3)
PQ_Y_P = 1  # rod flow stress Y_p (Pa)
PQ_AREA = 2  # rod cross-section A_p (m2)
PQ_RADIUS = 3  # rod radius a_p (m)
PQ_L_MIN = 4  # minimum rod length: erosion stops there (m)
PQ_RHO_T = 5  # target (ceramic) density (kg/m3)
PQ_R_T = 6  # target resistance R_t (Pa)
PQ_H_C = 7  # ceramic thickness h_c (m)
PQ_TAN_THETA = 8  # tan of the conoid half-angle
PQ_COS_THETA = 9  # cos of the conoid half-angle
PQ_CRACK_SPEED = 10  # conoid crack-front speed along the generatrix (m/s)
PQ_V_STOP = 11  # relative velocity below which erosion stops (m/s)
PQ_FLUX_FACTOR = 12  # c_f of the force A (Y_p + c_f rho_p (V-U)^2): 0.5 Tate, 1.0 momentum
N_PEN_PARAMS = 13

TWO_PI = 2.0 * math.pi


@numba.njit(cache=True, nogil=True)
def tate_penetration_velocity(v_rel, rho_p, y_p, rho_t, r_t):
    """Penetration velocity U from ``1/2 rho_p (V-U)^2 + Y_p = 1/2 rho_t U^2 + R_t`` (m/s).

    Returns 0 in dwell and ``v_rel`` in rigid penetration (Tate 1967).
    """
    if v_rel <= 0.0:
        return 0.0
    if 0.5 * rho_p * v_rel * v_rel + y_p <= r_t:
        return 0.0
    if y_p >= r_t + 0.5 * rho_t * v_rel * v_rel:
        return v_rel
    a = 2.0 * (r_t - y_p) / rho_p
    mu2 = rho_t / rho_p
    if abs(1.0 - mu2) < 1e-9:
        return 0.5 * v_rel - 0.5 * a / v_rel
    return (v_rel - math.sqrt(mu2 * v_rel * v_rel + a * (1.0 - mu2))) / (1.0 - mu2)


@numba.njit(cache=True, nogil=True)
def penetration_step(state, params, v_target, m_target, dt, ledger):
    """Advance the rod by dt against a target moving at ``v_target``; return the force (N).

    ``state`` (N_PEN_STATE,) updated in place; ``params`` (N_PEN_PARAMS,); ``v_target`` the
    target's velocity at n+1/2 along the shot line (m/s; the plate centre's W velocity);
    ``m_target`` the total (3D) target mass moving with the impact point (kg; used only when the
    residual rod rides); ``dt`` (s); ``ledger`` (N_SLOTS,) gets ERODED in J/rad.
    The returned force (total N, +W) acts on the target during the next velocity update.
    """
    rho_p = params[PQ_RHO_P]
    y_p = params[PQ_Y_P]
    area = params[PQ_AREA]
    v = state[PS_V]
    length = state[PS_L]
    mass = rho_p * area * length
    ke_old = 0.5 * mass * v * v
    v_rel = v - v_target
    phase = state[PS_PHASE]
    if phase != PH_RIDING and (length <= params[PQ_L_MIN] or v_rel <= params[PQ_V_STOP]):
        phase = PH_RIDING
    force = 0.0
    if phase == PH_RIDING:
        u = 0.0
        pressure = 0.0
        if v_rel > 0.0:
            if m_target > 0.0:
                jmp = v_rel * mass * m_target / (mass + m_target)
            else:
                jmp = v_rel * mass
            v -= jmp / mass
            force = jmp / dt
            pressure = force / area
    else:
        r_t = params[PQ_R_T]
        rho_t = params[PQ_RHO_T]
        at_backing = state[PS_DEPTH] >= params[PQ_H_C]
        if at_backing:
            u = 0.0
        else:
            u = tate_penetration_velocity(v_rel, rho_p, y_p, rho_t, r_t)
        c_f = params[PQ_FLUX_FACTOR]
        if u >= v_rel:
            phase = PH_RIGID
            pressure = r_t + 0.5 * rho_t * v_rel * v_rel
        else:
            if at_backing:
                phase = PH_BACKING
            elif u == 0.0:
                phase = PH_DWELL
            else:
                phase = PH_PENETRATE
            pressure = y_p + c_f * rho_p * (v_rel - u) ** 2
        force = area * pressure
        if phase == PH_RIGID:
            v -= pressure / (rho_p * length) * dt
        else:
            v -= y_p / (rho_p * length) * dt
            length -= (v_rel - u) * dt
            if length < params[PQ_L_MIN]:
                length = params[PQ_L_MIN]
        depth = state[PS_DEPTH] + u * dt
        state[PS_DEPTH] = min(depth, params[PQ_H_C])
    mass = rho_p * area * length
    ke_new = 0.5 * mass * v * v
    work = 0.5 * (state[PS_FORCE] + force) * v_target * dt
    ledger[ERODED] += (ke_old - ke_new - work) / TWO_PI
    state[PS_V] = v
    state[PS_L] = length
    state[PS_U] = u
    state[PS_PHASE] = phase
    state[PS_T] += dt
    state[PS_FORCE] = force
    state[PS_PRESSURE] = pressure
    state[PS_WORK] += work
    state[PS_MASS] = mass
    return force


@numba.njit(cache=True, nogil=True)
def projectile_kinetic_energy(state):
    """Rod kinetic energy per radian, ``1/2 m V^2 / (2 pi)`` (J/rad), for the driver's KINETIC."""
    return 0.5 * state[PS_MASS] * state[PS_V] * state[PS_V] / TWO_PI


@numba.njit(cache=True, nogil=True)
def conoid_radius(params, t):
    """Conoid base radius ``a(t) = a_p + tan(theta) min(h_c, c_crack t cos(theta))`` (m).

    Florence 1969 / Woodward 1990 final radius ``a_p + h_c tan(theta)``; growth at the crack
    speed along the cone's generatrix [A].
    """
    depth = params[PQ_CRACK_SPEED] * max(t, 0.0) * params[PQ_COS_THETA]
    return params[PQ_RADIUS] + params[PQ_TAN_THETA] * min(params[PQ_H_C], depth)


@numba.njit(cache=True, nogil=True)
def conoid_load(R, force, a, f):
    """ADD the conoid load to plate nodes: uniform pressure over r <= a on linear segments.

    ``R`` (n,) current node radii (m); ``force`` total force (N, +W); ``a`` load radius (m),
    capped at ``R[-1]``; ``f`` (n, 2) nodal forces (N/rad), the W column receives the consistent
    loads ``p int N_i r dr``, summing to ``force/(2 pi)``. Returns the pressure (Pa).
    """
    n = R.shape[0]
    a_eff = min(a, R[n - 1])
    if a_eff <= 0.0 or force == 0.0:
        return 0.0
    p = force / (math.pi * a_eff * a_eff)
    for e in range(n - 1):
        if R[e] >= a_eff:
            break
        dr, ni, nj = _segment_disc_moments(R[e], R[e + 1], a_eff)
        if dr <= 0.0:
            continue
        f[e, 1] += p * ni / dr
        f[e + 1, 1] += p * nj / dr
    return p


@numba.njit(cache=True, nogil=True)
def _segment_disc_moments(ri, rj, a):
    """``(dr, dr int_ri^b N_i r dr, dr int_ri^b N_j r dr)`` of the linear segment [ri, rj] cut
    at ``b = min(rj, a)``: the consistent shares of a uniform load on r <= a, times dr."""
    dr = rj - ri
    b = min(rj, a)
    q2 = 0.5 * (b * b - ri * ri)
    q3 = (b * b * b - ri * ri * ri) / 3.0
    return dr, rj * q2 - q3, q3 - ri * q2


@numba.njit(cache=True, nogil=True)
def conoid_mean_velocity(R, W, a):
    """Velocity of the conoid under a uniform pressure: ``sum w_i W_i / sum w_i`` (m/s).

    ``w_i = int_0^a N_i r dr`` are the consistent weights of ``conoid_load`` (the share of a
    uniform pressure on r <= a that node i takes), so the load's power is exactly
    ``F x`` this velocity. On a plate of uniform areal mass they are also the lumped nodal
    masses inside the conoid, so it is the conoid's momentum-mean velocity too [A: the riding
    rod's plastic impulse is against the conoid's mass, ``target_mass_within``, and so at its
    velocity]. ``R`` (n,) current radii, ``W`` (n,) velocities along the shot line, ``a`` the
    load radius (capped at ``R[-1]``); below one segment it is W[0].
    """
    n = R.shape[0]
    a_eff = min(a, R[n - 1])
    num = 0.0
    den = 0.0
    for e in range(n - 1):
        if R[e] >= a_eff:
            break
        dr, ni, nj = _segment_disc_moments(R[e], R[e + 1], a_eff)
        if dr <= 0.0:
            continue
        wi = ni / dr
        wj = nj / dr
        num += wi * W[e] + wj * W[e + 1]
        den += wi + wj
    return num / den if den > 0.0 else W[0]


@numba.njit(cache=True, nogil=True)
def target_mass_within(R, mass, a):
    """Total (3D) mass of plate nodes with current radius <= a: ``2 pi sum m_i`` (kg)."""
    total = 0.0
    for i in range(R.shape[0]):
        if R[i] <= a:
            total += mass[i]
    return TWO_PI * total


def projectile_params(
    *,
    mass: float,
    diameter: float,
    rod_density: float,
    flow_stress: float,
    target_density: float,
    target_resistance: float,
    ceramic_thickness: float,
    conoid_half_angle_deg: float,
    crack_speed: float,
    residual_length_fraction: float = 0.05,
    length: float | None = None,
    v_stop: float = 1.0,
    momentum_flux_factor: float = 0.5,
) -> np.ndarray:
    """Parameter vector of ``penetration_step`` from named values (SI: kg, m, Pa, m/s, deg).

    Effective rod [A]: a homogeneous cylinder of the bullet's mass and diameter, ``A_p = pi d^2/4``
    and ``L0 = m/(rho_p A_p)``; if ``length`` is given instead, ``rho_p = m/(A_p L0)`` (the density
    argument is then ignored). ``L_min = residual_length_fraction L0``. ``momentum_flux_factor``
    c_f: 0.5 is Tate's interface pressure; 1.0 makes the force momentum-consistent (module
    docstring). ``v_stop``: relative velocity at which erosion ends (m/s).
    Preset names: mass_g, diameter_mm, rod_density_kg_m3, flow_stress_pa,
    residual_length_fraction; sic: density_kg_m3, target_resistance_pa, conoid_half_angle_deg,
    crack_speed_m_s.
    """
    area = math.pi * diameter * diameter / 4.0
    if length is not None:
        rod_density = mass / (area * length)
    l0 = mass / (rod_density * area)
    theta = math.radians(conoid_half_angle_deg)
    p = np.zeros(N_PEN_PARAMS)
    p[PQ_RHO_P] = rod_density
    p[PQ_Y_P] = flow_stress
    p[PQ_AREA] = area
    p[PQ_RADIUS] = 0.5 * diameter
    p[PQ_L_MIN] = residual_length_fraction * l0
    p[PQ_RHO_T] = target_density
    p[PQ_R_T] = target_resistance
    p[PQ_H_C] = ceramic_thickness
    p[PQ_TAN_THETA] = math.tan(theta)
    p[PQ_COS_THETA] = math.cos(theta)
    p[PQ_CRACK_SPEED] = crack_speed
    p[PQ_V_STOP] = v_stop
    p[PQ_FLUX_FACTOR] = momentum_flux_factor
    return p


def rod_length(params: np.ndarray, mass: float) -> float:
    """Initial effective rod length ``m/(rho_p A_p)`` (m)."""
    return mass / (params[PQ_RHO_P] * params[PQ_AREA])


def normal_velocity(velocity: float, obliquity_deg: float) -> float:
    """Normal-incidence velocity ``v cos(obliquity)`` (m/s) [P]."""
    return velocity * math.cos(math.radians(obliquity_deg))


def init_penetration_state(params: np.ndarray, mass: float, velocity_normal: float) -> np.ndarray:
    """State at first contact (t = 0): full rod at the normal impact velocity."""
    s = np.zeros(N_PEN_STATE)
    s[PS_V] = velocity_normal
    s[PS_L] = rod_length(params, mass)
    s[PS_MASS] = mass
    s[PS_PHASE] = PH_DWELL
    return s
