"""Verification of the laminate shell kernel (PHYSICS.md section 5, item 5).

Each test drives ``plate_forces`` through the product's integrator (``_run_plate`` below sets up
the laminate alone: BCs u_r = psi = 0 on the axis, optional clamped edge) and compares with an
analytic answer.
"""

import math

import numpy as np
import pytest

from solver.kernels import ledger as lg
from solver.kernels import penetration as pen
from solver.kernels import plate as pk
from solver.kernels import timeloop as tl
from solver.kernels.penetration import conoid_load, projectile_params
from solver.kernels.tile import tile_crack_state
from solver.plate_mesh import (
    build_plate,
    disc_shares,
    effective_membrane_modulus,
    init_segment_state,
    permanent_set,
    plate_params,
    plate_params_from_moduli,
    ply_failure_map,
)
from solver.state import (
    EnergyLedger,
    empty_body,
    empty_contact,
    empty_laminate,
    empty_projectile,
    empty_recorder,
    new_recorder,
    new_sources,
)


def _load_rows(n, shares, t_tab, force_tab):
    """Source rows (kind 6) of a piecewise-linear total force ``force_tab`` at ``t_tab``,
    shared over the nodes by ``shares``: a step to the first value, then one ramp a segment."""
    rows = []
    ramps = [(0.0, force_tab[0], 0.0)] + [
        (t_tab[j], force_tab[j + 1] - force_tab[j], t_tab[j + 1] - t_tab[j])
        for j in range(len(t_tab) - 1)
    ]
    for t_on, amp, ramp in ramps:
        for i in range(n):
            if amp != 0.0 and shares[i] != 0.0:
                row = np.zeros(tl.N_SRC)
                row[tl.SRC_KIND] = 6.0
                row[tl.SRC_INDEX] = i
                row[tl.SRC_COMP] = 1
                row[tl.SRC_AMP] = amp * shares[i]
                row[tl.SRC_T_ON] = t_on
                row[tl.SRC_T_OFF] = 1.0e30
                row[tl.SRC_RAMP] = ramp
                rows.append(row)
    return np.array(rows) if rows else None


def _run_plate(
    r0, X, psi, m, m_psi, seg_state, params, t_tab, force_tab, load_radius, t_end,
    tssfac, damping, clamp_edge, drive_w0, ledger, hist,
):  # fmt: skip
    """One plate through the product's integrator (``timeloop.advance``, empty projectile and
    body); returns (W_ext, KE, n_steps). ``X``, ``psi``, ``seg_state`` and ``ledger`` are
    updated in place.

    External load: the total force interpolated from (t_tab, force_tab), shared as
    ``conoid_load`` shares it over r <= load_radius of the reference geometry (source rows of
    kind 6). ``drive_w0`` >= 0 prescribes node 0's W velocity. ``damping`` is mass-proportional
    (dynamic relaxation). ``hist[k]`` = W of node 0 by step (sampled at the first step).
    """
    n = X.shape[0]
    fixed = np.zeros((n, 3))
    fixed[0, 0] = fixed[0, 2] = 1.0  # the axis: no radial motion, no rotation
    prescribed = np.zeros((n, 3))
    if drive_w0 >= 0.0:
        fixed[0, 1] = 1.0
        prescribed[0, 1] = drive_w0
    if clamp_edge:
        fixed[n - 1, :] = 1.0
    laminate = empty_laminate()._replace(
        reference_radius=r0, position=X, initial_position=X.copy(), rotation=psi,
        velocity=np.zeros((n, 2)), rotation_rate=np.zeros(n), mass=m, rotary_inertia=m_psi,
        fixed=fixed, prescribed_velocity=prescribed, segment_state=seg_state, params=params,
        force=np.zeros((n, 2)), rod_force=np.zeros((n, 2)), held_force=np.zeros((n, 2)),
        moment=np.zeros(n),
        segment_output=np.zeros((n - 1, pk.N_SEG_OUT)), half_thickness=0.0,
        damping_alpha=float(damping), active=True,
    )  # fmt: skip
    shares = np.zeros((n, 2))
    conoid_load(X[:, 0].copy(), 1.0, load_radius, shares)
    energy = EnergyLedger(ledger, np.zeros(lg.N_SLOTS))
    states = (empty_projectile(), laminate, empty_contact(), empty_body(),
              new_sources(_load_rows(n, shares[:, 1], t_tab, force_tab)), energy)  # fmt: skip
    clock = tl.new_clock(t_end, tssfac)
    clock[tl.CL_DT_RAW] = tl.evaluate_forces(0.0, 0.0, clock, *states)
    interval = tssfac * clock[tl.CL_DT_RAW]
    recorder = new_recorder([tl.PR_PLATE_DISP_W], [0], hist.shape[0], interval)
    tl.start_recording(recorder, states[0], laminate, states[3], energy.at_step, clock)
    while tl.advance(100_000, clock, *states, recorder, empty_recorder()) == tl.RUN_CHUNK_DONE:
        pass
    hist[: recorder.next_row[0]] = recorder.rows[: recorder.next_row[0], 0]
    return float(ledger[lg.EXTERNAL]), float(energy.at_step[lg.KINETIC]), int(recorder.next_row[0])


def _uhmwpe_params(**over):
    """The sic10_uhmwpe12 laminate with the preset values (solver/presets/materials/uhmwpe.json)."""
    kw = dict(
        h=0.012, rho=970.0, E1=35e9, E2=35e9, G12=0.5e9, nu12=0.0, G13=0.3e9,
        kappa=5.0 / 6.0, slip_stress=40e6, fail_strain=0.03, bending_residual=0.05,
        delamination_strength=1e6,
    )  # fmt: skip
    kw.update(over)
    return plate_params(**kw)


def test_effective_modulus_range():
    """Cross-ply compliance average gives 0.5-5 GPa over E1 25-55 GPa, G12 0.19-2 GPa."""
    for e1 in (25e9, 55e9):
        for g12 in (0.19e9, 2e9):
            e_m = effective_membrane_modulus(e1, 3e9, g12, 0.3)
            assert 0.5e9 <= e_m <= 5.5e9
    # closed form: E1 = E2 = 35 GPa, G12 = 0.5 GPa, nu12 = 0
    assert effective_membrane_modulus(35e9, 35e9, 0.5e9, 0.0) == pytest.approx(
        1.0 / (0.75 / 35e9 + 0.125 / 0.5e9), rel=1e-12
    )


def test_mindlin_clamped_plate_uniform_pressure():
    """Clamped circular Mindlin plate under uniform p: w0 = p a^4/(64 D) + p a^2/(4 kappa G h).

    E = 1 GPa, nu = 0.3, G13 = 10 MPa (E/100, so the shear term is 64 % of w0), kappa = 5/6,
    h = 10 mm, a = 100 mm, p = 1 kPa (w0/h = 0.005: membrane action negligible). Dynamic
    relaxation with mass-proportional damping. Tolerance 2 %.
    """
    a, h, e, nu, g, kap, p = 0.1, 0.01, 1e9, 0.3, 1e7, 5.0 / 6.0, 1e3
    params = plate_params_from_moduli(
        h=h, rho=1000.0, E_membrane=e, E_bending=e, nu_bending=nu, G13=g, kappa=kap,
        hoop_tension_only=False,
    )  # fmt: skip
    mesh = build_plate(radius=a, n_segments=80, params=params)
    d = e * h**3 / (12.0 * (1.0 - nu * nu))
    w_bend = p * a**4 / (64.0 * d)
    w_shear = p * a**2 / (4.0 * kap * g * h)
    X = mesh.X0.copy()
    psi = np.zeros(mesh.n_nodes)
    led = np.zeros(lg.N_SLOTS)
    force = p * math.pi * a * a
    _run_plate(
        mesh.r0, X, psi, mesh.mass, mesh.mass_psi, mesh.seg_state, params,
        np.array([0.0, 1.0]), np.array([force, force]), a, 0.03, 0.9, 1500.0, True, -1.0,
        led, np.zeros(1),
    )  # fmt: skip
    assert w_shear / (w_bend + w_shear) > 0.3
    assert X[0, 1] == pytest.approx(w_bend + w_shear, rel=0.02)


def test_smith_transverse_wave_speed():
    """Membrane struck transversely at V: kink speed U = c [sqrt(eps(1+eps)) - eps] (Smith).

    A 1D string is the limit of the axisymmetric membrane far from the axis: a 1 m strip at
    r = 1000 m (hoop strain ~ 1e-5), pure membrane (no bending, G13 = 0), E = 2 GPa,
    rho = 1000 kg/m3. The end is driven at V from Smith's V(eps) for eps = 2 %
    [L: Smith, McCrackin & Schiefer, Textile Res J 28 (1958) 288]. Tolerance 2 % on U and on
    the strain behind the longitudinal wave.
    """
    e, rho, eps = 2e9, 1000.0, 0.02
    c = math.sqrt(e / rho)
    v_imp = c * math.sqrt(2.0 * eps * math.sqrt(eps * (1.0 + eps)) - eps * eps)
    u_smith = c * (math.sqrt(eps * (1.0 + eps)) - eps)
    params = plate_params_from_moduli(
        h=0.001, rho=rho, E_membrane=e, E_bending=e, nu_bending=0.0, G13=0.0, bending_factor=0.0
    )
    n = 2000
    r0 = 1000.0 + np.linspace(0.0, 1.0, n + 1)
    X = np.zeros((n + 1, 2))
    X[:, 0] = r0
    seg = init_segment_state(r0, X, rho * 0.001)
    base = disc_shares(r0, r0[-1]) - disc_shares(r0, r0[0])
    m = rho * 0.001 * base
    t_end = 0.75 / c
    led = np.zeros(lg.N_SLOTS)
    _run_plate(
        r0, X, np.zeros(n + 1), m, m * 1e-6, seg, params, np.array([0.0, 1.0]),
        np.zeros(2), 0.0, t_end, 0.9, 0.0, False, v_imp, led, np.zeros(1),
    )  # fmt: skip
    w0 = X[0, 1]
    x = X[:, 0] - r0[0]
    span = u_smith * t_end
    sel = (x > 0.2 * span) & (x < 0.7 * span)
    slope = np.polyfit(x[sel], X[sel, 1], 1)[0]
    u_num = w0 / abs(slope) / t_end
    assert u_num == pytest.approx(u_smith, rel=0.02)
    mid = (seg[:, pk.S_RM0] - r0[0] > 0.3 * span) & (seg[:, pk.S_RM0] - r0[0] < 0.7 * span)
    assert np.mean(seg[mid, pk.S_EPS_S]) == pytest.approx(eps, rel=0.02)


def test_large_deflection_energy_bound_and_ledger():
    """Insert in a clamped frame under a 6 N s central pulse over r <= 20 mm.

    Energy bound: stored (internal) + dissipated (draw-in) <= work done by the load; ledger
    closes: KE + INTERNAL + DRAWIN = W_ext within 1 % of W_ext. Deflection is large (> h).
    """
    params = _uhmwpe_params()
    mesh = build_plate(
        radius=0.143, n_segments=50, params=params, ceramic_thickness=0.01,
        ceramic_density=3215.0, ceramic_radius=0.126,
    )  # fmt: skip
    X = mesh.X0.copy()
    psi = np.zeros(mesh.n_nodes)
    led = np.zeros(lg.N_SLOTS)
    t_tab = np.array([0.0, 30e-6, 60e-6, 1.0])
    f_tab = np.array([0.0, 2e5, 0.0, 0.0])
    hist = np.zeros(200000)
    w_ext, ke, k = _run_plate(
        mesh.r0, X, psi, mesh.mass, mesh.mass_psi, mesh.seg_state, params, t_tab, f_tab, 0.02,
        1.5e-3, 0.9, 0.0, True, -1.0, led, hist,
    )  # fmt: skip
    bfd_peak = hist[:k].max()
    assert bfd_peak > 0.012
    stored_dissipated = led[lg.INTERNAL] + led[lg.DRAWIN_FRICTION]
    assert stored_dissipated <= w_ext * 1.005
    assert led[lg.DRAWIN_FRICTION] > 0.0
    assert ke + stored_dissipated == pytest.approx(w_ext, rel=0.01)
    # the insert's permanent set is readable after the run
    ps = permanent_set(mesh.seg_state)
    assert np.max(ps["slip_meridional"]) > 0.0
    assert ply_failure_map(mesh.seg_state).shape == (50,)


def test_stable_step_scales_with_dr():
    """Mindlin with reduced shear integration: halving dr halves the stable step (within 5 %)."""
    params = _uhmwpe_params(bending_residual=1.0, delamination_strength=1e30)
    steps = []
    for n_seg in (40, 80):
        mesh = build_plate(radius=0.143, n_segments=n_seg, params=params)
        n = mesh.n_nodes
        steps.append(
            pk.plate_forces(
                mesh.r0,
                mesh.X0.copy(),
                np.zeros(n),
                np.zeros((n, 2)),
                np.zeros(n),
                mesh.seg_state,
                params,
                0.0,
                np.zeros((n, 2)),
                np.zeros(n),
                np.zeros(lg.N_SLOTS),
                np.zeros((n - 1, pk.N_SEG_OUT)),
            )  # fmt: skip
        )
    assert steps[1] / steps[0] == pytest.approx(0.5, rel=0.05)


def _stretch_call(mesh, X, params):
    n = mesh.n_nodes
    f = np.zeros((n, 2))
    out = np.zeros((n - 1, pk.N_SEG_OUT))
    pk.plate_forces(
        mesh.r0, X, np.zeros(n), np.zeros((n, 2)), np.zeros(n), mesh.seg_state, params, 0.0, f,
        np.zeros(n), np.zeros(lg.N_SLOTS), out,
    )  # fmt: skip
    return f, out


def test_hoop_is_tension_only():
    """Radial contraction gives no compressive hoop resultant; expansion gives tension."""
    params = _uhmwpe_params(slip_stress=1e12, fail_strain=1.0)
    mesh = build_plate(radius=0.1, n_segments=10, params=params)
    X = mesh.X0.copy()
    X[:, 0] *= 0.99
    _, out = _stretch_call(mesh, X, params)
    assert np.all(out[:, pk.O_N_T] == 0.0)
    assert np.all(out[:, pk.O_N_S] < 0.0)  # the meridional direction keeps its stiffness
    X[:, 0] = mesh.r0 * 1.01
    _, out = _stretch_call(mesh, X, params)
    e_m = params[pk.P_E_MEM]
    assert out[:, pk.O_N_T] == pytest.approx(e_m * 0.012 * 0.01, rel=1e-6)


def test_drawin_slip_leaves_permanent_set():
    """Equibiaxial stretch past the flow stress, then unloading: the slip strain stays.

    Flow at sigma_slip = 40 MPa (elastic limit sigma/E_m = 1.1 %); stretch to 5 %, unload to 3 %
    (elastic: meridional compression below the flow stress, hoop slack), then to the permanent
    set itself, where both resultants vanish.
    """
    sig = 40e6
    params = _uhmwpe_params(slip_stress=sig, fail_strain=1.0)
    mesh = build_plate(radius=0.1, n_segments=10, params=params)
    e_m = params[pk.P_E_MEM]
    strain = 0.05
    X = mesh.X0.copy()
    X[:, 0] = mesh.r0 * (1.0 + strain)
    _, out = _stretch_call(mesh, X, params)
    assert out[:, pk.O_N_T] == pytest.approx(sig * 0.012, rel=1e-9)
    expected_set = strain - sig / e_m
    X[:, 0] = mesh.r0 * 1.03
    _, out = _stretch_call(mesh, X, params)
    assert out[:, pk.O_SLIP_T] == pytest.approx(expected_set, rel=1e-9)
    assert out[:, pk.O_SLIP_S] == pytest.approx(expected_set, rel=1e-9)
    assert np.all(out[:, pk.O_N_T] == 0.0)  # wrinkled on unloading
    assert out[:, pk.O_N_S] == pytest.approx(e_m * 0.012 * (0.03 - expected_set), rel=1e-9)
    X[:, 0] = mesh.r0 * (1.0 + expected_set)
    _, out = _stretch_call(mesh, X, params)
    assert np.max(np.abs(out[:, pk.O_N_S])) < 1e-6 * sig * 0.012
    assert np.max(np.abs(out[:, pk.O_N_T])) < 1e-6 * sig * 0.012
    assert permanent_set(mesh.seg_state)["slip_hoop"] == pytest.approx(expected_set, rel=1e-9)


def test_ply_failure_is_irreversible():
    """Past the failure strain the membrane loses its stiffness and does not regain it."""
    params = _uhmwpe_params(slip_stress=1e12, fail_strain=0.03)
    mesh = build_plate(radius=0.1, n_segments=10, params=params)
    X = mesh.X0.copy()
    X[:, 0] = mesh.r0 * 1.02
    _, out = _stretch_call(mesh, X, params)
    assert np.all(out[:, pk.O_DMG] == 0.0)
    n_before = out[:, pk.O_N_T].copy()
    X[:, 0] = mesh.r0 * 1.05  # past e_f (1 + soften) = 3.75 %
    _stretch_call(mesh, X, params)
    assert np.all(ply_failure_map(mesh.seg_state) == 1.0)
    X[:, 0] = mesh.r0 * 1.02
    _, out = _stretch_call(mesh, X, params)
    assert np.all(out[:, pk.O_DMG] == 1.0)
    assert np.all(out[:, pk.O_N_T] == 0.0)
    assert np.all(n_before > 0.0)


def test_struck_tile_as_a_clamped_mindlin_plate():
    """The tile layer alone (PHYSICS.md 5.9): a clamped SiC disc under uniform p matches
    ``w0 = p a^4/(64 D) + p a^2/(4 kappa G h)`` within 2 %.

    SiC E = 448 GPa, nu = 0.16, G = 193 GPa, kappa = 5/6, h = 10 mm, a = 28.2 mm (the 50 mm
    tile's equal-area radius), p = 1 MPa (w0/h = 4e-5). The laminate layer under it is made
    negligible (moduli 1 kPa), so the tile's terms of the kernel carry the load; the shear term
    is a third of w0. Dynamic relaxation.
    """
    a, h, e, nu, g, kap, p = 0.0282, 0.01, 448e9, 0.16, 193e9, 5.0 / 6.0, 1e6
    params = plate_params_from_moduli(
        h=1e-3, rho=1.0, E_membrane=1e3, E_bending=1e3, nu_bending=0.0, G13=1e3, kappa=kap,
        hoop_tension_only=False, tile_modulus=e, tile_poisson=nu, tile_shear_modulus=g,
    )  # fmt: skip
    mesh = build_plate(
        radius=a, n_segments=40, params=params, ceramic_thickness=h, ceramic_density=3215.0,
        tile_thickness=h, tile_radius=a,
    )  # fmt: skip
    assert np.all(mesh.seg_state[:, pk.S_TILE_H] == h)
    assert np.all(mesh.seg_state[:, pk.S_TILE_COVER] == 1.0)
    d = e * h**3 / (12.0 * (1.0 - nu * nu))
    w_bend = p * a**4 / (64.0 * d)
    w_shear = p * a**2 / (4.0 * kap * g * h)
    X = mesh.X0.copy()
    psi = np.zeros(mesh.n_nodes)
    led = np.zeros(lg.N_SLOTS)
    force = p * math.pi * a * a
    _run_plate(
        mesh.r0, X, psi, mesh.mass, mesh.mass_psi, mesh.seg_state, params,
        np.array([0.0, 1.0]), np.array([force, force]), a, 4e-4, 0.9, 4e5, True, -1.0,
        led, np.zeros(1),
    )  # fmt: skip
    assert w_shear / (w_bend + w_shear) > 0.25
    assert X[0, 1] == pytest.approx(w_bend + w_shear, rel=0.02)


def test_tile_cracks_follow_the_crack_fronts():
    """Radial cracks reach r = a_p + c t, the cone's depth is c t cos(theta) with base radius
    a_p + depth tan(theta): each segment's intact-hoop fraction and in-cone fraction are the
    parts of its length beyond and inside those fronts, the ligament is h0 (1 - depth/h_c)
    and zero once the cone is through; the tile covers its equal-area radius, in proportion on
    the segment its edge crosses. Irreversible: an earlier time changes nothing back."""
    h_c, c, theta, tile_r = 0.01, 3000.0, 65.0, 0.0282
    proj = projectile_params(
        mass=0.0104, diameter=7.92e-3, rod_density=7850.0, flow_stress=1.5e9,
        target_density=3215.0, target_resistance=6e9, ceramic_thickness=h_c,
        conoid_half_angle_deg=theta, crack_speed=c,
    )  # fmt: skip
    params = _uhmwpe_params(tile_modulus=448e9, tile_poisson=0.16, tile_shear_modulus=193e9)
    mesh = build_plate(
        radius=0.143, n_segments=143, params=params, ceramic_thickness=h_c,
        ceramic_density=3215.0, tile_thickness=h_c, tile_radius=tile_r,
    )  # fmt: skip
    seg = mesh.seg_state
    r_in, r_out = mesh.r0[:-1], mesh.r0[1:]

    def covered(front):
        return np.clip((front - r_in) / (r_out - r_in), 0.0, 1.0)

    assert np.allclose(seg[:, pk.S_TILE_COVER], covered(tile_r))
    assert 0.0 < seg[28, pk.S_TILE_COVER] < 1.0  # the edge at 28.2 mm crosses segment 28
    a_p = proj[pen.PQ_RADIUS]
    on_tile = seg[:, pk.S_TILE_COVER] > 0.0
    t = 2e-6
    tile_crack_state(seg, proj, t)
    depth = c * t * math.cos(math.radians(theta))
    cone = a_p + depth * math.tan(math.radians(theta))
    assert np.allclose(seg[on_tile, pk.S_TILE_HOOP], 1.0 - covered(a_p + c * t)[on_tile])
    assert np.allclose(seg[on_tile, pk.S_TILE_CONE], covered(cone)[on_tile])
    assert np.allclose(seg[on_tile, pk.S_TILE_H], h_c * (1.0 - depth / h_c))
    before = seg.copy()
    tile_crack_state(seg, proj, 0.0)  # irreversible
    assert np.array_equal(seg, before)
    t_through = h_c / (c * math.cos(math.radians(theta)))
    tile_crack_state(seg, proj, 1.01 * t_through)
    assert np.all(seg[on_tile, pk.S_TILE_H] == 0.0)
    cone_base = a_p + h_c * math.tan(math.radians(theta))
    assert np.allclose(seg[on_tile, pk.S_TILE_CONE], covered(cone_base)[on_tile])
    assert np.all(seg[~on_tile, pk.S_TILE_H0] == 0.0)


def test_delamination_lowers_the_bending_stiffness_irreversibly():
    """Interlaminar damage ``d = clamp((tau/tau_s - 1)/soften, 0, 1)`` from the peak shear
    stress ``tau = 3/2 kappa G13 |gamma|``: below the strength the bending moment is the intact
    stack's, past ``tau_s (1 + soften)`` it is ``f_res`` of it, and it stays so when the shear
    is gone."""
    tau_s, f_res, soften = 1e6, 0.05, 0.5
    params = _uhmwpe_params(delamination_strength=tau_s, bending_residual=f_res)
    params[pk.P_DELAM_SOFTEN] = soften
    mesh = build_plate(radius=0.1, n_segments=10, params=params)
    n = mesh.n_nodes
    kgh = params[pk.P_KAPPA] * params[pk.P_G13] * params[pk.P_H]

    def moment(psi_rate, w_tilt):
        X = mesh.X0.copy()
        X[:, 1] = w_tilt * mesh.r0  # a chord rotation: shear strain beta - psi
        psi = psi_rate * mesh.r0
        out = np.zeros((n - 1, pk.N_SEG_OUT))
        pk.plate_forces(
            mesh.r0, X, psi, np.zeros((n, 2)), np.zeros(n), mesh.seg_state, params, 1e-7,
            np.zeros((n, 2)), np.zeros(n), np.zeros(lg.N_SLOTS), out,
        )  # fmt: skip
        return mesh.seg_state[:, pk.S_M_S].copy(), out

    tau_of = lambda gam: 1.5 * kgh * gam / params[pk.P_H]  # noqa: E731
    gam_low = 0.5 * tau_s * params[pk.P_H] / (1.5 * kgh)
    assert tau_of(gam_low) == pytest.approx(0.5 * tau_s)
    m_intact, out = moment(0.01, 0.0)
    m_low, out = moment(0.01, math.tan(gam_low))
    assert np.all(out[:, pk.O_DELAM] == 0.0)
    assert m_low[1:] == pytest.approx(m_intact[1:], rel=1e-6)
    gam_high = 2.0 * tau_s * params[pk.P_H] / (1.5 * kgh)
    moment(0.0, math.tan(gam_high))
    assert np.all(mesh.seg_state[:, pk.S_DELAM] == 1.0)
    m_after, out = moment(0.01, 0.0)
    assert m_after[1:] == pytest.approx(f_res * m_intact[1:], rel=1e-6)
