"""Tissue material table: integer model ids, named columns and the Python row builder.

A material is one float64 row of ``N_COLS`` columns; the tissue kernel reads the row of each
element through ``mat[e]`` (row index) and dispatches on ``row[C_MODEL]`` (a model id), so any
choice of materials and effects is data, never a recompilation. The stress laws themselves are
in ``tissue_laws.py``.

Models and their baseline data (PHYSICS.md 2.3):

- ``ELASTIC`` (muscle, filling): nearly incompressible, ``p = K (V0/V - 1)`` (LS-DYNA's
  ``mu = rho/rho0 - 1``), hypoelastic shear ``G`` with the Jaumann rate. rho 1050, K 2.4 GPa
  (range 2.2-2.6 GPa) [L]; G 1 MPa [A] (range 10 kPa-10 MPa).
- ``BONE`` (ribs, sternum; cortical): elastic-viscoplastic J2 with linear hardening,
  Cowper-Symonds rate factor on the yield stress and Lemaitre damage. rho 2000, E 14.7 GPa,
  nu 0.3, yield 101.4 MPa, C 2.5 /s, P 7 [L: VIVA+, Iraeus et al. 2020]; hardening modulus
  1 GPa, Lemaitre S 0.02 MPa, s 1, onset at zero plastic strain, critical damage 0.5 [A]
  (these put D = 0.5 near 2-3 % plastic strain, the order of rib cortical failure strain).
- ``CARTILAGE`` (costal cartilage): elastic-plastic J2. rho 1000, E 49 MPa, nu 0.4, yield
  4.85 MPa [L: VIVA+]; perfectly plastic (hardening 0) [A].
- ``LUNG``: compaction EOS ``p = K0 mu / (1 - mu/mu_max)``, ``mu = 1 - V/V0`` [L: Rice 1983,
  K0 = rho c^2 with rho 300-600 kg/m3, c 25-70 m/s], ``mu_max`` the air fraction (0.5-0.8) [A],
  G = 0 and a tensor (deviatoric) viscosity ``s = 2 eta D'`` (0.01-10 Pa s) [A], as LS-DYNA's
  elastic-fluid material has. Defaults rho 400, c 40 m/s (K0 0.64 MPa), mu_max 0.65, eta 1 Pa s.
- ``HEART``: foam-like volumetric loading curve with damage on unloading [A]:
  ``p_L = scale K mu / (1 - mu/mu_lock)``, unloading
  ``p = p_L [1 - (1 - HU)(1 - (mu/mu_peak)^SHAPE)]``
  (the hysteretic unloading of LS-DYNA's low-density foam, *MAT_057), small shear G and tensor
  viscosity. Defaults rho 1050, K 5 MPa, mu_lock 0.5, scale 1 (range 0.5-2), HU 0.2, SHAPE 4,
  G 0.1 MPa, eta 1 Pa s [A].

Effect slots (all off = 0 in the baseline; the laws honour them when non-zero):

- Prony shear terms ``prony_g1, prony_tau1, prony_g2, prony_tau2`` (ELASTIC):
  ``G(t) = G + G1 exp(-t/tau1) + G2 exp(-t/tau2)`` (G the long-term modulus), Maxwell branches
  integrated exactly over a step for constant rate [L: Simo & Hughes, Computational Inelasticity,
  1998, ch. 10]. Effect `tissue_viscoelasticity`.
- Cowper-Symonds ``cs_c, cs_p`` on ELASTIC: the elastic deviatoric stress is scaled by
  ``1 + (eps_dot/C)^(1/P)`` (a dynamic shear modulus; eps_dot the equivalent deviatoric rate)
  [A, after Cowper & Symonds 1957]. On BONE/CARTILAGE the same columns scale the yield stress.
  Effect `strain_rate_hardening`.
- ``stiffening`` s_c and ``permanent_set`` eps_ps (ELASTIC, LUNG, HEART; effect `compaction`):
  tissue hit before is stiffer by ``(1 + s_c)`` (ELASTIC: shear moduli; LUNG: K0; HEART: the
  curve) and denser, ``rho0 = rho / (1 - eps_ps)``; lung and heart have less air/void left,
  ``mu_max' = (mu_max - eps_ps) / (1 - eps_ps)``. The mesh as built is the stress-free,
  already-compacted state (a caller that wants the set as geometry shortens the layer) [A].
- Hourglass (every model): the kernel's stiffness uses the modulus
  ``M_hg = hg_scale (2 G_inst + hg_bulk K_t)``, times the global coefficient ``hg_coef``.
  The shear part is Flanagan & Belytschko's (1981) 2 mu; the bulk fraction ``hg_bulk``
  (ELASTIC 0.001, so 2.4 MPa for muscle; BONE, CARTILAGE 0.01; LUNG 1.0 as it has no
  shear; HEART 0.1) is there so that very soft or
  shear-free tissue still resists hourglass modes (K-based stiffness alone stiffens soft
  tissue that flows aside: 0.1 K is 240 times a 1 MPa shear modulus) [A].
"""

from __future__ import annotations

import numpy as np

# model ids (stored as float in column C_MODEL)
ELASTIC = 0
BONE = 1
CARTILAGE = 2
LUNG = 3
HEART = 4
MODEL_NAMES = {
    ELASTIC: "elastic",
    BONE: "bone",
    CARTILAGE: "cartilage",
    LUNG: "lung",
    HEART: "heart",
}

# columns of the material table
C_MODEL = 0
C_RHO = 1  # density as given, kg/m3
C_RHO0 = 2  # derived: reference density after permanent set, rho / (1 - eps_ps)
C_K = 3  # bulk modulus (ELASTIC, BONE, CARTILAGE); K0 (LUNG); curve modulus (HEART), Pa
C_G = 4  # shear modulus (long-term for Prony), Pa
C_E = 5  # derived Young's modulus, Pa (Lemaitre damage energy)
C_NU = 6  # derived Poisson ratio
C_YIELD = 7  # initial yield stress, Pa (0 = no plasticity)
C_HARDENING = 8  # linear plastic hardening modulus H, Pa
C_CS_C = 9  # Cowper-Symonds C, 1/s (0 = off)
C_CS_P = 10  # Cowper-Symonds P
C_DAMAGE_S = 11  # Lemaitre damage strength S, Pa (0 = no damage)
C_DAMAGE_EXP = 12  # Lemaitre exponent s
C_DAMAGE_THRESHOLD = 13  # plastic strain at damage onset
C_DAMAGE_CRITICAL = 14  # critical damage D_c: the element fails (no shear, no tension)
C_ETA = 15  # tensor (deviatoric) viscosity, Pa s
C_MU_MAX = 16  # LUNG air fraction mu_max / HEART locking strain, as given
C_MU_MAX_EFF = 17  # derived after permanent set
C_CURVE_SCALE = 18  # HEART loading-curve scale
C_HU = 19  # HEART hysteretic unloading factor
C_SHAPE = 20  # HEART unloading shape exponent
C_PRONY_G1 = 21
C_PRONY_TAU1 = 22
C_PRONY_G2 = 23
C_PRONY_TAU2 = 24
C_STIFFENING = 25  # compaction stiffening factor s_c
C_PERMANENT_SET = 26  # permanent-set volumetric strain eps_ps
C_HG_SCALE = 27  # per-material multiplier of the hourglass stiffness
C_HG_BULK = 28  # fraction of the tangent bulk modulus in the hourglass modulus
N_COLS = 29

# per-element history (hist[e, :])
H_V0 = 0  # reference volume per radian, m3/rad
H_EPS_P = 1  # equivalent plastic strain
H_DAMAGE = 2  # Lemaitre damage D
H_MU_PEAK = 3  # largest compression mu reached (HEART unloading)
H_Q = 4  # bulk viscosity q at the last step, Pa
H_SEL = 5  # 4 slots: elastic (undamaged, rate-free) deviatoric stress rr, zz, tt, rz
H_PRONY1 = 9  # 4 slots: Maxwell branch 1 deviatoric stress
H_PRONY2 = 13  # 4 slots: Maxwell branch 2
N_HIST = 17

_COMMON = {"hg_scale": 1.0, "hg_bulk": 0.01}
_SOFT_EFFECTS = {"stiffening": 0.0, "permanent_set": 0.0}
_DEFAULTS: dict[int, dict[str, float]] = {
    ELASTIC: {
        "rho": 1050.0, "K": 2.4e9, "G": 1.0e6, "eta": 0.0,
        "prony_g1": 0.0, "prony_tau1": 0.0, "prony_g2": 0.0, "prony_tau2": 0.0,
        "cs_c": 0.0, "cs_p": 0.0, **_SOFT_EFFECTS, **_COMMON, "hg_bulk": 0.001,
    },
    BONE: {
        "rho": 2000.0, "E": 14.7e9, "nu": 0.3, "yield_stress": 101.4e6, "hardening": 1.0e9,
        "cs_c": 2.5, "cs_p": 7.0, "damage_s": 0.02e6, "damage_exponent": 1.0,
        "damage_threshold": 0.0, "damage_critical": 0.5, **_COMMON,
    },
    CARTILAGE: {
        "rho": 1000.0, "E": 49.0e6, "nu": 0.4, "yield_stress": 4.85e6, "hardening": 0.0,
        "cs_c": 0.0, "cs_p": 0.0, "damage_s": 0.0, "damage_exponent": 1.0,
        "damage_threshold": 0.0, "damage_critical": 0.5, **_COMMON,
    },
    LUNG: {
        "rho": 400.0, "K0": 400.0 * 40.0**2, "mu_max": 0.65, "eta": 1.0, "G": 0.0,
        **_SOFT_EFFECTS, **_COMMON, "hg_bulk": 1.0,
    },
    HEART: {
        "rho": 1050.0, "K": 5.0e6, "mu_max": 0.5, "curve_scale": 1.0, "hu": 0.2, "shape": 4.0,
        "G": 0.1e6, "eta": 1.0, **_SOFT_EFFECTS, **_COMMON, "hg_bulk": 0.1,
    },
}  # fmt: skip

_COLUMN_OF = {
    "rho": C_RHO, "K": C_K, "K0": C_K, "G": C_G, "yield_stress": C_YIELD,
    "hardening": C_HARDENING, "cs_c": C_CS_C, "cs_p": C_CS_P, "damage_s": C_DAMAGE_S,
    "damage_exponent": C_DAMAGE_EXP, "damage_threshold": C_DAMAGE_THRESHOLD,
    "damage_critical": C_DAMAGE_CRITICAL, "eta": C_ETA, "mu_max": C_MU_MAX,
    "curve_scale": C_CURVE_SCALE, "hu": C_HU, "shape": C_SHAPE, "prony_g1": C_PRONY_G1,
    "prony_tau1": C_PRONY_TAU1, "prony_g2": C_PRONY_G2, "prony_tau2": C_PRONY_TAU2,
    "stiffening": C_STIFFENING, "permanent_set": C_PERMANENT_SET, "hg_scale": C_HG_SCALE,
    "hg_bulk": C_HG_BULK,
}  # fmt: skip


def material_defaults(model: int) -> dict[str, float]:
    """The default parameters of a model id (a copy; SI units)."""
    if model not in _DEFAULTS:
        raise ValueError(f"unknown tissue material model id {model!r}")
    return dict(_DEFAULTS[model])


def material_row(model: int, **params: float) -> np.ndarray:
    """One row of the material table for ``model`` with ``params`` over the defaults.

    Rejects parameter names the model does not have and values outside their physical
    domain (ValueError). ``E``/``nu`` are the elastic constants of BONE and CARTILAGE;
    ELASTIC, LUNG (``K0``) and HEART give ``K`` and ``G`` directly. Derived columns
    (rho0, E, nu, mu_max_eff) are filled here; see the module docstring for each law.
    """
    values = material_defaults(model)
    unknown = sorted(set(params) - set(values))
    if unknown:
        raise ValueError(
            f"{MODEL_NAMES[model]}: unknown parameter(s) {unknown}; allowed {sorted(values)}"
        )
    if model == LUNG and "rho" in params and "K0" not in params:
        values["K0"] = params["rho"] * 40.0**2  # keep the default sound speed 40 m/s
    values.update({k: float(v) for k, v in params.items()})
    for name, val in values.items():
        if not np.isfinite(val) or val < 0.0:
            raise ValueError(f"{MODEL_NAMES[model]}: {name} must be finite and >= 0, got {val}")
    if values["rho"] <= 0.0:
        raise ValueError(f"{MODEL_NAMES[model]}: rho must be > 0")
    row = np.zeros(N_COLS)
    row[C_MODEL] = float(model)
    if model in (BONE, CARTILAGE):
        e_mod, nu = values.pop("E"), values.pop("nu")
        if e_mod <= 0.0 or not 0.0 <= nu < 0.5:
            raise ValueError(f"{MODEL_NAMES[model]}: need E > 0 and 0 <= nu < 0.5")
        row[C_K] = e_mod / (3.0 * (1.0 - 2.0 * nu))
        row[C_G] = e_mod / (2.0 * (1.0 + nu))
        if not 0.0 < values["damage_critical"] < 1.0:
            raise ValueError(f"{MODEL_NAMES[model]}: damage_critical must be in (0, 1)")
    for name, val in values.items():
        row[_COLUMN_OF[name]] = val
    k, g = row[C_K], row[C_G]
    if k <= 0.0:
        raise ValueError(f"{MODEL_NAMES[model]}: bulk modulus must be > 0")
    row[C_E] = 9.0 * k * g / (3.0 * k + g)
    row[C_NU] = (3.0 * k - 2.0 * g) / (2.0 * (3.0 * k + g))
    eps_ps = row[C_PERMANENT_SET]
    if eps_ps >= 0.5:
        raise ValueError(f"{MODEL_NAMES[model]}: permanent_set must be < 0.5")
    row[C_RHO0] = row[C_RHO] / (1.0 - eps_ps)
    if model in (LUNG, HEART):
        mu_max = row[C_MU_MAX]
        if not eps_ps < mu_max < 1.0:
            raise ValueError(f"{MODEL_NAMES[model]}: need permanent_set < mu_max < 1")
        row[C_MU_MAX_EFF] = (mu_max - eps_ps) / (1.0 - eps_ps)
    for g_col, tau_col in ((C_PRONY_G1, C_PRONY_TAU1), (C_PRONY_G2, C_PRONY_TAU2)):
        if row[g_col] > 0.0 and row[tau_col] <= 0.0:
            raise ValueError(f"{MODEL_NAMES[model]}: a Prony term with G > 0 needs tau > 0")
    if (row[C_CS_C] > 0.0) != (row[C_CS_P] > 0.0):
        raise ValueError(f"{MODEL_NAMES[model]}: Cowper-Symonds needs both cs_c and cs_p > 0")
    return row


def material_table(rows: list[np.ndarray]) -> np.ndarray:
    """Stack rows from ``material_row`` into the (n_materials, N_COLS) table the kernel reads."""
    table = np.ascontiguousarray(np.vstack(rows), dtype=np.float64)
    if table.shape[1] != N_COLS:
        raise ValueError("material rows must come from material_row")
    return table


def element_density(mat: np.ndarray, table: np.ndarray) -> np.ndarray:
    """Reference density of each element (rho0, after permanent set), for lumped masses."""
    return table[np.asarray(mat, dtype=np.int64), C_RHO0].copy()


def wave_modulus0(table: np.ndarray) -> np.ndarray:
    """Small-strain P-wave modulus rho c^2 of each material row (K + 4/3 G_instantaneous)."""
    k = table[:, C_K] * np.where(table[:, C_MODEL] == HEART, table[:, C_CURVE_SCALE], 1.0)
    g_inst = table[:, C_G] + table[:, C_PRONY_G1] + table[:, C_PRONY_G2]
    return k + 4.0 / 3.0 * g_inst
