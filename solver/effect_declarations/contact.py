"""Declarations of the insert-chest interface effects: air gap, curvature mismatch, trauma pad.

Implemented in ``solver.effects.contact_effects`` (contact arrays of the built model).
"""

from __future__ import annotations

from .base import PHYSICAL_CHANNELS, Effect, EffectParam

ARMOR_BODY_GAP = Effect(
    name="armor_body_gap",
    summary="An air gap between the insert's back face and the chest",
    mechanism=(
        "The laminate bulges freely across the gap before it meets the chest, so it reaches "
        "the body later and faster; the body's resistance starts later and BFD grows."
    ),
    params=(
        EffectParam(
            "gap_mm",
            "mm",
            0.0,
            0.0,
            20.0,
            "[A] fitting gaps from the carrier, posture and breathing, up to 20 mm",
        ),
    ),  # fmt: skip
    channels=PHYSICAL_CHANNELS,
    source="PHYSICS.md 2.4; kernels.contact (gap0)",
    equations="gap0_j += g: contact overlap z_p(r_j) - z_j - gap0_j (push-only penalty)",
)

CURVATURE_MISMATCH = Effect(
    name="curvature_mismatch",
    summary="The chest is more curved than the 400 mm insert: a gap growing with radius",
    mechanism=(
        "Insert and chest touch at the impact point only; away from it the gap "
        "g(r) = r^2/2 (1/R_chest - 1/R_insert) leaves the laminate's outer part unsupported "
        "until it has bulged across it."
    ),
    params=(
        EffectParam(
            "chest_radius_mm",
            "mm",
            400.0,
            200.0,
            400.0,
            "[A] mean anterior chest curvature of an AM50 torso, 200 mm (strongly curved) "
            "to 400 mm (matching the insert, off)",
        ),
    ),  # fmt: skip
    channels=PHYSICAL_CHANNELS,
    source="PHYSICS.md 2.4; sagitta of two tangent spheres (Johnson, Contact Mechanics 1985)",
    equations="gap0_j += r_j^2/2 (1/R_chest - 1/R_insert), R_insert = 400 mm",
)

TRAUMA_PAD = Effect(
    name="trauma_pad",
    summary="A soft trauma-attenuating pad between insert and chest",
    mechanism=(
        "A foam layer in series with the body spreads the bulge's load over time: softer "
        "coupling, lower and later pressure peaks in the chest wall."
    ),
    params=(
        EffectParam(
            "thickness_mm",
            "mm",
            0.0,
            0.0,
            10.0,
            "[A] trauma-attenuating backings of closed-cell foam are a few mm to 10 mm thick",
        ),
        EffectParam(
            "modulus_mpa",
            "MPa",
            1.0,
            0.2,
            5.0,
            "[A] compressive modulus of closed-cell PE/EVA foams before densification",
        ),
    ),  # fmt: skip
    channels=PHYSICAL_CHANNELS,
    source="[A] Winkler pad in series with the contact penalty (module docstring)",
    equations="1/k_j = 1/kc_j + t/(E A_j), A_j = int r dr of node j; laminate and gap0 moved by -t",
)

EFFECTS = (ARMOR_BODY_GAP, CURVATURE_MISMATCH, TRAUMA_PAD)
