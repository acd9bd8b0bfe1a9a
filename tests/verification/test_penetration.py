"""Verification of the eroding rod, dwell and conoid load (PHYSICS.md section 5, item 6).

Closed forms of the Tate-Alekseevskii rod against a fixed target with constant resistance
(Tate 1967): with ``L dV/dt = -Y/rho_p`` and ``dL/dt = -(V - U)``,
``ln(L/L0) = (rho_p/Y) int_V0^V (v - U(v)) dv``. For equal densities
``U = V/2 - (R_t - Y)/(rho V)``, so ``ln(L/L0) = (rho/Y)[(V^2 - V0^2)/4 + B ln(V/V0)]`` with
``B = (R_t - Y)/rho``; in dwell (U = 0) ``L = L0 exp(-rho_p (V0^2 - V^2)/(2 Y))``.
"""

import math

import numba
import numpy as np
import pytest
from scipy.integrate import quad

from solver.kernels import ledger as lg
from solver.kernels import penetration as pn


@numba.njit(cache=True)
def _run_rod(state, params, m_target, free_target, dt, n_steps, hist, ledger):
    """Drive ``penetration_step`` for n_steps; target fixed or a free rigid mass.

    ``hist[k] = (V, L, depth, force, v_target)`` after step k. Returns the target velocity.
    """
    v_t = 0.0
    for k in range(n_steps):
        force = pn.penetration_step(state, params, v_t, m_target, dt, ledger)
        if free_target:
            v_t += dt * force / m_target
        hist[k, 0] = state[pn.PS_V]
        hist[k, 1] = state[pn.PS_L]
        hist[k, 2] = state[pn.PS_DEPTH]
        hist[k, 3] = force
        hist[k, 4] = v_t
    return v_t


def _params(**over):
    kw = dict(
        mass=0.0104, diameter=7.92e-3, rod_density=8500.0, flow_stress=1.5e9,
        target_density=3215.0, target_resistance=6e9, ceramic_thickness=0.01,
        conoid_half_angle_deg=65.0, crack_speed=4000.0, residual_length_fraction=0.05,
    )  # fmt: skip
    kw.update(over)
    return pn.projectile_params(**kw)


def test_effective_rod_from_mass_and_diameter():
    """L0 = m / (rho_p pi d^2/4); a given length sets the density instead."""
    p = _params()
    area = math.pi * 7.92e-3**2 / 4.0
    assert pn.rod_length(p, 0.0104) == pytest.approx(0.0104 / (8500.0 * area), rel=1e-12)
    p2 = _params(length=0.03)
    assert p2[pn.PQ_RHO_P] == pytest.approx(0.0104 / (area * 0.03), rel=1e-12)
    assert pn.normal_velocity(872.1, 7.2) == pytest.approx(865.2, abs=0.05)


def test_tate_constant_resistance_matches_closed_form():
    """Equal densities, R_t > Y: L(V) and depth P(V) match the closed form within 0.5 %."""
    rho, y, r_t = 7850.0, 1.0e9, 3.0e9
    p = _params(rod_density=rho, target_density=rho, flow_stress=y, target_resistance=r_t,
                ceramic_thickness=10.0, residual_length_fraction=1e-4, v_stop=0.0)  # fmt: skip
    v0 = 1500.0
    st = pn.init_penetration_state(p, 0.0104, v0)
    l0 = st[pn.PS_L]
    hist = np.zeros((20000, 5))
    _run_rod(st, p, 1.0, False, 2e-9, 20000, hist, np.zeros(lg.N_SLOTS))
    b = (r_t - y) / rho
    v_dwell = math.sqrt(2.0 * (r_t - y) / rho)  # below this the rod dwells
    sel = hist[:, 0] > 1.05 * v_dwell
    assert sel.sum() > 1000
    v = hist[sel, 0]
    l_exact = l0 * np.exp(rho / y * ((v**2 - v0**2) / 4.0 + b * np.log(v / v0)))
    assert np.max(np.abs(hist[sel, 1] / l_exact - 1.0)) < 0.005

    def l_of(vv):
        return l0 * math.exp(rho / y * ((vv**2 - v0**2) / 4.0 + b * math.log(vv / v0)))

    k = np.nonzero(sel)[0][-1]
    v_k = hist[k, 0]
    depth_exact = quad(lambda vv: (vv / 2.0 - b / vv) * rho * l_of(vv) / y, v_k, v0)[0]
    assert hist[k, 2] == pytest.approx(depth_exact, rel=0.005)


def test_dwell_when_resistance_exceeds_stagnation_pressure():
    """R_t > 1/2 rho_p V^2 + Y_p: U = 0, no penetration; the rod erodes at its face,
    L = L0 exp(-rho_p (V0^2 - V^2)/(2 Y)), force = A (Y + 1/2 rho_p V^2). Tolerance 0.5 %."""
    rho, y, v0 = 8500.0, 1.5e9, 865.0
    r_t = 1.2 * (0.5 * rho * v0 * v0 + y)
    p = _params(flow_stress=y, target_resistance=r_t, residual_length_fraction=1e-3)
    st = pn.init_penetration_state(p, 0.0104, v0)
    l0 = st[pn.PS_L]
    n = 3000
    hist = np.zeros((n, 5))
    _run_rod(st, p, 1.0, False, 1e-8, n, hist, np.zeros(lg.N_SLOTS))
    assert np.all(hist[:, 2] == 0.0)
    sel = hist[:, 1] > 0.2 * l0
    v = hist[sel, 0]
    l_exact = l0 * np.exp(-rho * (v0**2 - v**2) / (2.0 * y))
    assert np.max(np.abs(hist[sel, 1] / l_exact - 1.0)) < 0.005
    # the force of step k is computed from the velocity before the step (hist[k-1])
    f_exact = p[pn.PQ_AREA] * (y + 0.5 * rho * hist[:-1, 0] ** 2)
    assert hist[1:, 3][sel[1:]] == pytest.approx(f_exact[sel[1:]], rel=1e-9)


def test_penetration_stops_at_ceramic_thickness_then_dwells():
    """Depth never exceeds h_c; the nose then dwells on the backing."""
    p = _params(target_resistance=5e9, ceramic_thickness=2e-3)
    st = pn.init_penetration_state(p, 0.0104, 1800.0)
    hist = np.zeros((3000, 5))
    _run_rod(st, p, 1.0, False, 1e-8, 3000, hist, np.zeros(lg.N_SLOTS))
    assert hist[:, 2].max() == pytest.approx(2e-3, rel=1e-12)
    assert st[pn.PS_PHASE] in (pn.PH_BACKING, pn.PH_RIDING)


def test_ledger_and_momentum_on_a_free_target():
    """Rod against a free rigid target: KE_rod + KE_target + 2 pi ERODED = KE_0 (0.1 %);
    in the riding phase the target gains exactly the momentum the rod loses."""
    p = _params()
    m_t = 0.25
    v0 = 865.2
    st = pn.init_penetration_state(p, 0.0104, v0)
    led = np.zeros(lg.N_SLOTS)
    n = 20000
    hist = np.zeros((n, 5))
    dt = 5e-9
    v_t = _run_rod(st, p, m_t, True, dt, n, hist, led)
    assert st[pn.PS_PHASE] == pn.PH_RIDING
    ke0 = 0.5 * 0.0104 * v0 * v0
    ke = 0.5 * st[pn.PS_MASS] * st[pn.PS_V] ** 2 + 0.5 * m_t * v_t**2
    assert ke + 2.0 * math.pi * led[lg.ERODED] == pytest.approx(ke0, rel=1e-3)
    assert led[lg.ERODED] > 0.0
    # impulse on the target equals its momentum
    assert np.sum(hist[:, 3]) * dt == pytest.approx(m_t * v_t, rel=1e-9)
    # riding: rod and target end at one velocity
    assert st[pn.PS_V] == pytest.approx(v_t, rel=1e-3)


def test_riding_impulse_conserves_momentum():
    """Plastic impulse of the residual rod on the target: m V + m_t v_t is conserved."""
    p = _params()
    st = pn.init_penetration_state(p, 0.0104, 100.0)
    st[pn.PS_PHASE] = pn.PH_RIDING
    st[pn.PS_L] = p[pn.PQ_L_MIN]
    m_rod = p[pn.PQ_RHO_P] * p[pn.PQ_AREA] * st[pn.PS_L]
    m_t = 3.0 * m_rod
    dt = 1e-7
    force = pn.penetration_step(st, p, 20.0, m_t, dt, np.zeros(lg.N_SLOTS))
    v_common = (m_rod * 100.0 + m_t * 20.0) / (m_rod + m_t)
    assert st[pn.PS_V] == pytest.approx(v_common, rel=1e-12)
    assert 20.0 + force * dt / m_t == pytest.approx(v_common, rel=1e-12)
    # a target running ahead of the rod is not pulled back (push only)
    assert pn.penetration_step(st, p, st[pn.PS_V] + 5.0, m_t, dt, np.zeros(lg.N_SLOTS)) == 0.0


def test_conoid_radius_and_load():
    """a(t) grows from a_p to a_p + h_c tan(theta) at the crack speed; the load is a uniform
    pressure F/(pi a^2) on r <= a whose nodal forces sum to F/(2 pi) per radian."""
    p = _params()
    a_p = 3.96e-3
    a_final = a_p + 0.01 * math.tan(math.radians(65.0))
    assert pn.conoid_radius(p, 0.0) == pytest.approx(a_p, rel=1e-12)
    t_form = 0.01 / (4000.0 * math.cos(math.radians(65.0)))
    assert pn.conoid_radius(p, 0.5 * t_form) == pytest.approx(0.5 * (a_p + a_final), rel=1e-9)
    assert pn.conoid_radius(p, 10 * t_form) == pytest.approx(a_final, rel=1e-12)
    R = np.linspace(0.0, 0.143, 51)
    f = np.zeros((51, 2))
    press = pn.conoid_load(R, 1e5, a_final, f)
    assert press == pytest.approx(1e5 / (math.pi * a_final**2), rel=1e-12)
    assert f[:, 1].sum() == pytest.approx(1e5 / (2.0 * math.pi), rel=1e-12)
    assert np.all(f[R > a_final + 0.143 / 50, 1] == 0.0)
    assert np.all(f[:, 0] == 0.0)
    # a uniform pressure over the whole plate gives the consistent loads p int N_i r dr
    f[:] = 0.0
    pn.conoid_load(R, 1e5, 1.0, f)
    dr = R[1]
    assert f[10, 1] == pytest.approx(1e5 / (math.pi * 0.143**2) * R[10] * dr, rel=1e-9)
    m = np.ones(51)
    assert pn.target_mass_within(R, m, 0.0145) == pytest.approx(2.0 * math.pi * 6.0, rel=1e-12)


def test_conoid_mean_velocity_is_the_load_weighted_mean():
    """The riding rod meets the conoid's velocity: sum w_i W_i / sum w_i with the consistent
    weights w_i = int N_i r dr of a uniform pressure. Linear W = c r on r <= a gives the exact
    disc mean int c r r dr / int r dr = 2 c a / 3; a uniform W gives W; the load's power is
    F times it; on the whole plate it is the momentum mean of masses m_i = int N_i r dr."""
    R = np.linspace(0.0, 0.143, 51)
    a = R[9]
    assert pn.conoid_mean_velocity(R, np.full(51, 37.0), a) == pytest.approx(37.0, rel=1e-12)
    c = 2.0e3
    assert pn.conoid_mean_velocity(R, c * R, a) == pytest.approx(2.0 * c * a / 3.0, rel=1e-12)
    a_mid = 0.5 * (R[9] + R[10])  # inside a segment: the exact integral still
    assert pn.conoid_mean_velocity(R, c * R, a_mid) == pytest.approx(
        2.0 * c * a_mid / 3.0, rel=1e-12
    )
    W = 50.0 + 30.0 * np.sin(R / 0.01)  # a ringing plate
    f = np.zeros((51, 2))
    pn.conoid_load(R, 1e5, a_mid, f)
    power = float(f[:, 1] @ W) * 2.0 * math.pi
    assert power == pytest.approx(1e5 * pn.conoid_mean_velocity(R, W, a_mid), rel=1e-12)
    dr = R[1]
    m = np.array([dr * (R[i] / 2.0 + dr / 6.0) if i < 50 else 0.0 for i in range(51)])
    m[1:] += np.array([dr * (R[i] / 2.0 - dr / 6.0) for i in range(1, 51)])  # int N_i r dr
    assert pn.conoid_mean_velocity(R, W, 1.0) == pytest.approx(float(m @ W / m.sum()), rel=1e-12)
    assert pn.conoid_mean_velocity(R, W, 0.0) == W[0]


def test_momentum_consistent_flux_factor():
    """c_f = 1 in dwell on a fixed target: impulse on the target = rod momentum lost (0.5 %);
    Tate's c_f = 1/2 passes less."""
    impulses = []
    for c_f in (1.0, 0.5):
        p = _params(momentum_flux_factor=c_f, residual_length_fraction=0.2)
        st = pn.init_penetration_state(p, 0.0104, 865.2)
        n = 8000
        hist = np.zeros((n, 5))
        dt = 5e-9
        _run_rod(st, p, 1e9, False, dt, n, hist, np.zeros(lg.N_SLOTS))
        k = np.nonzero(hist[:, 1] > p[pn.PQ_L_MIN])[0][-1]  # last eroding step
        lost = 0.0104 * 865.2 - p[pn.PQ_RHO_P] * p[pn.PQ_AREA] * hist[k, 1] * hist[k, 0]
        impulses.append((hist[: k + 1, 3].sum() * dt, lost))
    assert impulses[0][0] == pytest.approx(impulses[0][1], rel=0.005)
    assert impulses[1][0] < 0.9 * impulses[1][1]
