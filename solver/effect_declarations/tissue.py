"""Declarations of the effects on the body's materials: cavity gaps, Prony relaxation, rate
hardening, compaction.

Implemented in ``solver.effects.tissue_effects`` (tissue material table, lumped masses).
"""

from __future__ import annotations

import json
from importlib import resources

from .base import PHYSICAL_CHANNELS, Effect, EffectParam

CAVITY_GAPS = Effect(
    name="cavity_gaps",
    summary="The unfilled thorax: the cavity filling becomes a soft tissue-gas mixture",
    mechanism=(
        "The paper filled the thorax's cavities with muscle-like tissue; real cavities hold "
        "gas and loose tissue. A gas fraction in the filling makes it very compliant (Wood's "
        "mixture), so the chest wall moves more freely into the cavity and organ pressures "
        "change."
    ),
    params=(
        EffectParam(
            "gas_fraction",
            "1",
            0.0,
            0.0,
            0.8,
            "[A] gas volume fraction of the filling: 0 the paper's filled cavity, 0.8 nearly "
            "empty (lung tissue holds 0.5-0.8 air, tissue_materials)",
        ),
    ),
    channels=PHYSICAL_CHANNELS,
    source="Wood (1930), Brennen (1995) 1.13; PHYSICS.md 2.4",
    equations="1/K = phi/K_gas + (1-phi)/K_t, K_gas = 1.4 p0; rho = (1-phi) rho_t + phi rho_gas; "
    "G = (1-phi) G_t",
)

TISSUE_VISCOELASTICITY = Effect(
    name="tissue_viscoelasticity",
    summary="Prony relaxation of muscle and filling (a short-time shear modulus)",
    mechanism=(
        "Soft tissue is much stiffer in shear at short times than at long ones; a Maxwell "
        "branch adds a shear modulus G1 that relaxes with tau1, stiffening the chest wall "
        "during the first tens to hundreds of microseconds."
    ),
    params=(
        EffectParam(
            "g1_mpa",
            "MPa",
            0.0,
            0.0,
            10.0,
            "[A] PHYSICS.md 6 gives 10 kPa-10 MPa for the high-rate shear modulus; soft tissue "
            "stiffens by one to two orders of magnitude at high rate (Van Sligtenhorst et al., "
            "J Biomech 39 (2006) 1852)",
        ),
        EffectParam(
            "tau1_us",
            "us",
            100.0,
            10.0,
            1000.0,
            "[A] relaxation times over the event's span, 10 us to 1 ms",
        ),
    ),
    channels=PHYSICAL_CHANNELS,
    source="Simo & Hughes, Computational Inelasticity (1998) ch. 10; tissue_materials (Prony)",
    equations="G(t) = G + G1 exp(-t/tau1); h_dot + h/tau1 = 2 G1 D'",
)

STRAIN_RATE_HARDENING = Effect(
    name="strain_rate_hardening",
    summary="Cowper-Symonds rate hardening of the soft tissue (muscle, filling)",
    mechanism=(
        "Passive muscle stiffens strongly with strain rate; the deviatoric stress rises by "
        "1 + (eps_dot/C)^(1/P), so the chest wall resists the fast bulge more (PHYSICS.md 2.3)."
    ),
    params=(
        EffectParam(
            "increase_at_1000_per_s",
            "1",
            0.0,
            0.0,
            5.0,
            "[A] stress increase (eps_dot/C)^(1/P) at 1000/s; high-rate muscle data show "
            "several-fold increases (Van Sligtenhorst et al. 2006)",
        ),
        EffectParam(
            "exponent_p",
            "1",
            5.0,
            1.0,
            10.0,
            "[L] Cowper-Symonds P of 1-10 as for metals and bone (bone 7, VIVA+); [A] for soft "
            "tissue",
        ),
    ),
    channels=PHYSICAL_CHANNELS,
    source="Cowper & Symonds (1957); tissue_materials (cs_c, cs_p)",
    equations="s' = s (1 + (eps_dot/C)^(1/P)), C = 1000/s / increase^P",
)


def _load_compaction_defaults() -> dict[str, float]:
    """Calibrated defaults of ``compaction`` (data, written by tools/calibrate_compaction.py)."""
    text = resources.files("solver").joinpath("data", "compaction_defaults.json").read_text()
    data = json.loads(text)
    return {k: float(data[k]["value"]) for k in ("stiffening", "permanent_set", "radius_mm")}


_COMPACTION_DEFAULTS = _load_compaction_defaults()


COMPACTION = Effect(
    name="compaction",
    summary="Soft tissue compacted by earlier hits: permanent set and stiffening",
    mechanism=(
        "An earlier impact nearby left the tissue under it denser and stiffer; a later shot "
        "meets that tissue. Needs the earlier hits of a shot sequence (model.info "
        "'prior_hits'); on a single shot it does nothing."
    ),
    params=(
        EffectParam(
            "stiffening",
            "1",
            _COMPACTION_DEFAULTS["stiffening"],
            0.0,
            1.0,
            "[A] modulus increase s_c of hit tissue (solver/data/compaction_defaults.json)",
        ),
        EffectParam(
            "permanent_set",
            "1",
            _COMPACTION_DEFAULTS["permanent_set"],
            0.0,
            0.1,
            "volumetric permanent set; default calibrated to the paper's multi-hit observation "
            "(tools/calibrate_compaction.py, solver/data/compaction_defaults.json)",
        ),
        EffectParam(
            "radius_mm",
            "mm",
            _COMPACTION_DEFAULTS["radius_mm"],
            10.0,
            80.0,
            "[A] radius of the compacted zone around an earlier impact point",
        ),
    ),
    channels=PHYSICAL_CHANNELS,
    source="PHYSICS.md 2.4; tissue_materials (stiffening, permanent_set)",
    equations="f_e = min(1, sum_hits acos((r^2+d^2-a^2)/(2 r d))/pi); s_c,e = f_e s_c; "
    "eps_ps,e = f_e eps_ps; surface recess (contact gap) f_s eps_ps t_top",
)

EFFECTS = (CAVITY_GAPS, TISSUE_VISCOELASTICITY, STRAIN_RATE_HARDENING, COMPACTION)
