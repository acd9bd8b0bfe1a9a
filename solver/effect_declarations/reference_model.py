"""Declarations of the reference-model effects: numerics of another model, off in the baseline.

When data come from a finite-element model rather than a test (the paper's LS-DYNA thorax),
that model's numerics are part of how the numbers were made, as a sensor is part of a test
(PHYSICS.md 2.3.1, VALIDATION.md 7). These effects reproduce such numerics on the product's
own model so that the diagnosis can say whether a misfit is physics the model lacks or
numerics the reference has. They are never part of a preset.

Implemented in ``solver.effects.reference_model_effects`` (tissue material table).
"""

from __future__ import annotations

from .base import PHYSICAL_CHANNELS, Effect, EffectParam

REFERENCE_MODEL = "reference_model"

VOLUMETRIC_LOCKING = Effect(
    name="volumetric_locking",
    kind=REFERENCE_MODEL,
    summary="Shear stiffening of nearly incompressible layers meshed with linear tetrahedra",
    mechanism=(
        "Linear tetrahedra have one volumetric constraint per element and about five elements "
        "per node: in a nearly incompressible layer the constraints outnumber the free "
        "displacements and the mesh resists shape change with a stiffness of the order of "
        "the bulk modulus. The reference's muscle then compresses like a stiff solid under "
        "the bulge instead of flowing aside; published high-rate muscle shear stays at MPa "
        "scale, so this is the reference's numerics, not tissue."
    ),
    params=(
        EffectParam(
            "muscle_shear_fraction",
            "1",
            0.0,
            0.0,
            0.5,
            "[A] added shear modulus of the muscle layer as a fraction of its bulk modulus: "
            "0.04-0.4 (0.1-1 GPa at K 2.4 GPa) reproduces the reference's 1.22 mm compression "
            "(PHYSICS.md 2.3.1)",
        ),
        EffectParam(
            "filling_shear_fraction",
            "1",
            0.0,
            0.0,
            0.5,
            "[A] the same for the cavity filling, also a nearly incompressible layer of the "
            "reference's tetrahedral mesh",
        ),
    ),
    channels=PHYSICAL_CHANNELS,
    source=(
        "Hughes, The Finite Element Method (2000) 4.3 (constraint count); Bonet & Burton, "
        "Commun Numer Methods Eng 14 (1998) 437 (locking of linear tetrahedra)"
    ),
    equations="G' = G + alpha_layer K (alpha_layer = the layer's shear fraction)",
)

FLUID_VISCOSITY = Effect(
    name="fluid_viscosity",
    kind=REFERENCE_MODEL,
    summary="The elastic-fluid lung's tensor viscosity, scaled by element size and sound speed",
    mechanism=(
        "The reference's lung is LS-DYNA's elastic fluid (G = 0), whose deviatoric stress is "
        "a tensor viscosity VC dL a rho times the deviatoric strain rate: it grows with the "
        "element size dL and the sound speed a. The lung's equivalent stress, and so the "
        "rib-to-lung attenuation, is made of this numerical viscosity."
    ),
    params=(
        EffectParam(
            "vc",
            "1",
            0.0,
            0.0,
            0.5,
            "[L] LS-DYNA Keyword User's Manual, *MAT_ELASTIC_FLUID: tensor viscosity "
            "coefficient VC, 0.1-0.5 recommended; 0 off",
        ),
    ),
    channels=PHYSICAL_CHANNELS,
    source="LS-DYNA Keyword User's Manual, *MAT_ELASTIC_FLUID (MAT_001_FLUID); PHYSICS.md 2.3.1",
    equations="eta_e = eta + VC dL_e a rho, dL_e = A_e / max diagonal, a = sqrt(K0/rho)",
)

REFERENCE_LUNG = Effect(
    name="reference_lung",
    kind=REFERENCE_MODEL,
    summary="The reference's lung: a bulk response far stiffer than published lung data",
    mechanism=(
        "The paper's FE lung reports a right-lung positive peak pressure of 16.6 MPa "
        "(its Model 1) where its own test, and lungs of published stiffness (K0 0.03-3 MPa, "
        "Rice 1983), carry far less: its lung responds in bulk like soft tissue. The effect "
        "moves the lung's bulk modulus from the baseline's toward soft tissue's on a "
        "logarithmic scale."
    ),
    params=(
        EffectParam(
            "stiffness_fraction",
            "1",
            0.0,
            0.0,
            1.0,
            "[A] 0 the baseline lung (K0 from Rice 1983), 1 a lung with soft tissue's bulk "
            "modulus 2.2 GPa (the low end of PHYSICS.md 2.3's muscle range), the stiffness "
            "the reference's 16.6 MPa lung pressure implies (paper_targets.json, "
            "right_lung_pressure_sensitivity_MPa)",
        ),
    ),
    channels=PHYSICAL_CHANNELS,
    source=(
        "Gui, Zhu et al., CMES 148(1) 2026 (Model 1 lung pressure); Rice, Rev Respir Dis "
        "(1983) (lung K0); PHYSICS.md 2.3.1"
    ),
    equations="K0' = K0^(1-f) K_ref^f, K_ref = 2.2 GPa",
)

FOAM_HEART = Effect(
    name="foam_heart",
    kind=REFERENCE_MODEL,
    summary="The reference's heart as a low-density foam: no lateral expansion, shear of order K",
    mechanism=(
        "The paper models the heart as a rubber or foam with damage; LS-DYNA's low-density "
        "foam has a Poisson ratio of zero, so it compresses without lateral expansion and its "
        "equivalent stress is about its largest principal stress. The baseline heart is "
        "nearly incompressible with a small shear modulus, so its equivalent stress is a "
        "small fraction of its pressure and the rib-to-heart attenuation reads near 100 %."
    ),
    params=(
        EffectParam(
            "foam_fraction",
            "1",
            0.0,
            0.0,
            1.0,
            "[A] 0 the baseline heart, 1 a zero-Poisson foam (G = 3K/2) as LS-DYNA's "
            "*MAT_LOW_DENSITY_FOAM",
        ),
    ),
    channels=PHYSICAL_CHANNELS,
    source=(
        "LS-DYNA Keyword User's Manual, *MAT_LOW_DENSITY_FOAM (MAT_057); Gui, Zhu et al., "
        "CMES 148(1) 2026 (heart material); PHYSICS.md 2.3.1 (stress definitions)"
    ),
    equations="nu' = (1 - f) nu; G' = 3 K' (1 - 2 nu') / (2 (1 + nu')), K' = curve scale x K",
)

EFFECTS = (VOLUMETRIC_LOCKING, FLUID_VISCOSITY, REFERENCE_LUNG, FOAM_HEART)
