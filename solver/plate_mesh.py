"""Builder of the backing laminate's axisymmetric shell: nodes, lumped masses, parameters.

PHYSICS.md 2.2. Everything per radian. The kernel is ``solver.kernels.plate.plate_forces``.

Assumptions [A], documented where they act:
- the insert is treated as a disc of equal area, ``R_eq = sqrt(area/pi)`` (230 x 280 mm -> 143 mm);
- the reference shape is flat unless ``curvature_radius`` is given (the baseline puts the insert
  in full contact with the chest, so the 400 mm curvature only enters through the
  ``curvature_mismatch`` effect's gap profile; a curved reference ``W0 = R - sqrt(R^2 - r^2)``,
  edges toward the body, is available for that effect or for free-standing tests);
- the ceramic strike face adds translational mass over its own equal-area radius; tiles are
  joined by soft adhesive, so the joints carry no bending: only the struck tile, over its own
  equal-area radius, is also a plate layer (stiffness and rotary inertia, ``kernels.plate`` and
  ``kernels.tile``) until its cracks pass; the comminuted conoid moves with the backing as part
  of the lumped mass (Florence 1969);
- lumped masses are the row sums of the consistent axisymmetric mass of linear segments,
  ``m_i = mu L0 (2 r_i + r_j)/6`` per segment share (the kernel's stable-step bound uses the
  same shares).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from solver.kernels import plate as pk


def effective_membrane_modulus(E1: float, E2: float, G12: float, nu12: float) -> float:
    """Axisymmetric membrane modulus of a cross-ply laminate (Pa).

    Off-axis modulus of an orthotropic ply, ``1/E(theta) = cos^4/E1 + sin^4/E2 +
    (1/G12 - 2 nu12/E1) sin^2 cos^2`` [L: Jones, Mechanics of Composite Materials (1999) eq.
    2.97], averaged as a compliance around the circumference (Reuss, series average over all
    ply angles theta that a radial line crosses) [A]:
    ``1/E_m = 3/8 (1/E1 + 1/E2) + 1/8 (1/G12 - 2 nu12/E1)``.
    The in-plane shear compliance dominates, so E_m is 0.5-5 GPa for E1 25-55 GPa and G12
    0.19-2 GPa (PHYSICS.md 2.2), far below the fibre modulus.
    """
    compliance = 0.375 * (1.0 / E1 + 1.0 / E2) + 0.125 * (1.0 / G12 - 2.0 * nu12 / E1)
    if compliance <= 0.0:
        raise ValueError("laminate constants give a non-positive compliance")
    return 1.0 / compliance


def equivalent_radius(width: float, height: float) -> float:
    """Radius of the disc with the rectangle's area, ``sqrt(w h / pi)`` (m) [A]."""
    return math.sqrt(width * height / math.pi)


def plate_params_from_moduli(
    *,
    h: float,
    rho: float,
    E_membrane: float,
    E_bending: float,
    nu_bending: float,
    G13: float,
    kappa: float = 5.0 / 6.0,
    slip_stress: float = 1e30,
    fail_strain: float = 1e30,
    fail_soften: float = 0.25,
    bending_factor: float = 1.0,
    hoop_tension_only: bool = True,
    slip_hardening: float = 0.0,
    bending_residual: float = 1.0,
    delamination_strength: float = 1e30,
    delamination_soften: float = 0.5,
    tile_modulus: float = 0.0,
    tile_poisson: float = 0.0,
    tile_shear_modulus: float = 0.0,
) -> np.ndarray:
    """Parameter vector of ``plate_forces`` from moduli (SI: m, kg/m3, Pa).

    Defaults give an elastic, unbreakable shell without a tile layer and without
    delamination (for verification tests).
    """
    p = np.zeros(pk.N_PLATE_PARAMS)
    p[pk.P_H] = h
    p[pk.P_RHO] = rho
    p[pk.P_E_MEM] = E_membrane
    p[pk.P_E_BEND] = E_bending
    p[pk.P_NU_BEND] = nu_bending
    p[pk.P_BEND_FACTOR] = bending_factor
    p[pk.P_G13] = G13
    p[pk.P_KAPPA] = kappa
    p[pk.P_SLIP_STRESS] = slip_stress
    p[pk.P_FAIL_STRAIN] = fail_strain
    p[pk.P_FAIL_SOFTEN] = fail_soften
    p[pk.P_HOOP_TENSION_ONLY] = 1.0 if hoop_tension_only else 0.0
    p[pk.P_SLIP_HARDENING] = slip_hardening
    p[pk.P_BEND_RESIDUAL] = bending_residual
    p[pk.P_DELAM_STRENGTH] = delamination_strength
    p[pk.P_DELAM_SOFTEN] = delamination_soften
    p[pk.P_TILE_E] = tile_modulus
    p[pk.P_TILE_NU] = tile_poisson
    p[pk.P_TILE_G] = tile_shear_modulus
    if min(h, rho, E_membrane, fail_strain, fail_soften, delamination_soften) <= 0.0:
        raise ValueError("plate parameters out of range")
    if not 0.0 <= nu_bending < 0.5 or not 0.0 <= tile_poisson < 0.5:
        raise ValueError("plate parameters out of range")
    if not 0.0 < bending_residual <= 1.0 or delamination_strength <= 0.0:
        raise ValueError("plate parameters out of range")
    return p


def plate_params(
    *,
    h: float,
    rho: float,
    E1: float,
    E2: float,
    G12: float,
    nu12: float,
    G13: float,
    kappa: float = 5.0 / 6.0,
    slip_stress: float,
    fail_strain: float,
    bending_residual: float,
    delamination_strength: float,
    delamination_soften: float = 0.5,
    fail_soften: float = 0.25,
    nu_bending: float = 0.0,
    slip_hardening: float = 0.0,
    tile_modulus: float = 0.0,
    tile_poisson: float = 0.0,
    tile_shear_modulus: float = 0.0,
) -> np.ndarray:
    """Parameter vector of the UHMWPE laminate from named ply values (SI).

    Membrane and bending both use ``effective_membrane_modulus(E1, E2, G12, nu12)``; the
    bending stiffness starts from the intact stack's (factor 1) and falls with interlaminar
    shear damage to ``bending_residual`` (the delaminated sub-laminates) [A]. The struck tile's
    moduli (``tile_*``, 0: no tile layer) make it a Mindlin plate on the same nodes.
    Preset names: density_kg_m3 -> rho, e1_pa, e2_pa, g12_pa, nu12, g13_pa -> G13,
    shear_correction -> kappa, drawin_flow_stress_pa -> slip_stress, failure_strain,
    delaminated_bending_factor -> bending_residual,
    interlaminar_shear_strength_pa -> delamination_strength.
    """
    e_m = effective_membrane_modulus(E1, E2, G12, nu12)
    return plate_params_from_moduli(
        h=h,
        rho=rho,
        E_membrane=e_m,
        E_bending=e_m,
        nu_bending=nu_bending,
        G13=G13,
        kappa=kappa,
        slip_stress=slip_stress,
        fail_strain=fail_strain,
        fail_soften=fail_soften,
        bending_factor=1.0,
        hoop_tension_only=True,
        slip_hardening=slip_hardening,
        bending_residual=bending_residual,
        delamination_strength=delamination_strength,
        delamination_soften=delamination_soften,
        tile_modulus=tile_modulus,
        tile_poisson=tile_poisson,
        tile_shear_modulus=tile_shear_modulus,
    )


def disc_shares(r: np.ndarray, a: float) -> np.ndarray:
    """Per-node ``int_0^min(a, r_end) N_i(r) r dr`` for linear segments on radii ``r`` (m^2/rad).

    Sum over nodes = ``min(a, r[-1])^2 / 2``. Used for lumped masses (a = r[-1]) and partial
    coverage (the ceramic's radius).
    """
    out = np.zeros(r.shape[0])
    for e in range(r.shape[0] - 1):
        ri, rj = r[e], r[e + 1]
        if ri >= a:
            break
        b = min(rj, a)
        dr = rj - ri
        out[e] += (rj * (b * b - ri * ri) / 2.0 - (b**3 - ri**3) / 3.0) / dr
        out[e + 1] += ((b**3 - ri**3) / 3.0 - ri * (b * b - ri * ri) / 2.0) / dr
    return out


@dataclass
class PlateMesh:
    """The laminate shell at the reference state, per radian.

    ``r0`` (n,) reference radii; ``X0`` (n, 2) reference (R, W); ``mass`` (n,) translational
    lumped mass incl. the ceramic (kg/rad); ``mass_psi`` (n,) rotary inertia (kg m^2/rad);
    ``seg_state`` (n-1, N_SEG_STATE); ``params`` (N_PLATE_PARAMS,).
    """

    r0: np.ndarray
    X0: np.ndarray
    mass: np.ndarray
    mass_psi: np.ndarray
    seg_state: np.ndarray
    params: np.ndarray

    @property
    def n_nodes(self) -> int:
        return self.r0.shape[0]


def build_plate(
    *,
    radius: float,
    n_segments: int,
    params: np.ndarray,
    ceramic_thickness: float = 0.0,
    ceramic_density: float = 0.0,
    ceramic_radius: float | None = None,
    curvature_radius: float | None = None,
    tile_thickness: float = 0.0,
    tile_radius: float = 0.0,
) -> PlateMesh:
    """Uniform axisymmetric shell on [0, radius] with ``n_segments`` segments (SI units).

    The ceramic (thickness, density, equal-area radius; None = the whole plate) adds
    translational mass [A, module docstring]; over the struck tile's equal-area radius
    ``tile_radius`` it is also a plate layer of ``tile_thickness`` (stiffness from the
    parameters' ``P_TILE_*``, rotary inertia ``rho_c h_t^3/12``). ``curvature_radius`` None =
    flat.
    """
    r0 = np.linspace(0.0, radius, n_segments + 1)
    X0 = np.zeros((n_segments + 1, 2))
    X0[:, 0] = r0
    if curvature_radius is not None:
        if curvature_radius <= radius:
            raise ValueError("curvature radius must exceed the plate radius")
        X0[:, 1] = curvature_radius - np.sqrt(curvature_radius**2 - r0**2)
    h = params[pk.P_H]
    rho = params[pk.P_RHO]
    a_cer = radius if ceramic_radius is None else min(ceramic_radius, radius)
    mu_c = ceramic_thickness * ceramic_density
    seg_state = init_segment_state(r0, X0, rho * h, mu_c, a_cer)
    tile_rot = ceramic_density * tile_thickness**3 / 12.0
    seg_state[:, pk.S_ROT_MU] = rho * h**3 / 12.0
    if tile_thickness > 0.0:
        cover = np.clip((tile_radius - r0[:-1]) / np.diff(r0), 0.0, 1.0)
        on_tile = cover > 0.0
        seg_state[on_tile, pk.S_TILE_COVER] = cover[on_tile]
        seg_state[on_tile, pk.S_TILE_H0] = tile_thickness
        seg_state[on_tile, pk.S_TILE_H] = tile_thickness
        seg_state[:, pk.S_ROT_MU] += tile_rot * cover
    # slant-length factor per segment (1 for a flat plate)
    slant = seg_state[:, pk.S_L0] / np.diff(r0)
    base = disc_shares(r0, radius)
    cer = disc_shares(r0, a_cer) if mu_c > 0.0 else np.zeros_like(r0)
    # per-node slant factor: average of the adjacent segments'
    node_slant = np.ones_like(r0)
    node_slant[:-1] = slant
    node_slant[1:] = 0.5 * (node_slant[1:] + slant)
    node_slant[0] = slant[0]
    node_slant[-1] = slant[-1]
    mass = (rho * h * base + mu_c * cer) * node_slant
    rot = rho * h**3 / 12.0 * base * node_slant
    if tile_thickness > 0.0:
        rot = rot + tile_rot * disc_shares(r0, tile_radius) * node_slant
    return PlateMesh(r0=r0, X0=X0, mass=mass, mass_psi=rot, seg_state=seg_state, params=params)


def init_segment_state(
    r0: np.ndarray,
    X0: np.ndarray,
    mu_plate: float,
    mu_ceramic: float = 0.0,
    ceramic_radius: float = 0.0,
    damage: np.ndarray | None = None,
) -> np.ndarray:
    """Fresh segment state at the reference shape ``X0``; optionally carry a damage map.

    ``mu_plate`` = rho h (kg/m2); segments whose outer node lies inside ``ceramic_radius`` add
    ``mu_ceramic`` to their areal mass (used by the stable-step bound only). ``damage`` (n-1,)
    carries an earlier shot's ply-failure map (``ply_failure_map``) to a later one.
    """
    n = r0.shape[0]
    s = np.zeros((n - 1, pk.N_SEG_STATE))
    d = np.diff(X0, axis=0)
    s[:, pk.S_L0] = np.hypot(d[:, 0], d[:, 1])
    s[:, pk.S_RM0] = 0.5 * (X0[:-1, 0] + X0[1:, 0])
    s[:, pk.S_PHI0] = np.arctan2(d[:, 1], d[:, 0])
    s[:, pk.S_MU] = mu_plate + np.where(r0[1:] <= ceramic_radius, mu_ceramic, 0.0)
    s[:, pk.S_BEND] = 1.0
    s[:, pk.S_TILE_HOOP] = 1.0
    if damage is not None:
        s[:, pk.S_DMG] = np.clip(damage, 0.0, 1.0)
    return s


def permanent_set(seg_state: np.ndarray) -> dict[str, np.ndarray]:
    """Draw-in slip left in the laminate (meridional and hoop slip strains per segment)."""
    return {
        "r_mid_m": seg_state[:, pk.S_RM0].copy(),
        "slip_meridional": seg_state[:, pk.S_SLIP_S].copy(),
        "slip_hoop": seg_state[:, pk.S_SLIP_T].copy(),
    }


def ply_failure_map(seg_state: np.ndarray) -> np.ndarray:
    """Ply-failure damage per segment (0 intact .. 1 all plies broken), irreversible."""
    return seg_state[:, pk.S_DMG].copy()
