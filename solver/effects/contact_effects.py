"""Effects at the insert-chest interface: air gap, curvature mismatch, trauma pad.

All three act on the contact arrays of the built model (``kernels.contact``): ``gap0`` (the
initial gap subtracted from the overlap of each tissue surface node), the penalty stiffness
``kc`` and its dashpot ``cc``; the trauma pad also moves the laminate back by its thickness.
The baseline has the insert in full contact with the chest (PHYSICS.md 2.4).
"""

from __future__ import annotations

import numpy as np

from ..assembly import ShotModel
from . import Effect, EffectParam
from .model_edits import (
    BODY_CHANNELS,
    PLATE_CHANNELS,
    PROJECTILE_CHANNELS,
    refresh_contact,
    surface_tributary_area,
)

PHYSICAL_CHANNELS = PLATE_CHANNELS + PROJECTILE_CHANNELS + BODY_CHANNELS
INSERT_RADIUS_M = 0.4  # the paper's insert curvature [P]; model.info may carry the spec's


def apply_armor_body_gap(model: ShotModel, params: dict[str, float]) -> None:
    """Uniform air gap g between the insert's back face and the chest: ``gap0 += g``.

    Contact starts once the back face has crossed the gap (``kernels.contact``: overlap
    ``z_p - z_j - gap0``), the same as adding g to ``armor.standoff_mm``.
    """
    gap = params["gap_mm"] * 1e-3
    if gap > 0.0 and model.has_tissue:
        model.gap0 = model.gap0 + gap


def mismatch_gap_profile(r: np.ndarray, chest_radius: float, insert_radius: float) -> np.ndarray:
    """Radial gap between a spherical insert and a spherical chest touching on the axis (m).

    Two spheres tangent at r = 0 separate by ``g(r) = r^2/2 (1/R_chest - 1/R_insert)`` to
    second order in r/R (the sagitta of each surface is ``r^2/(2R)``) [L: elementary geometry,
    Hertz contact's initial separation, Johnson, Contact Mechanics (1985) 4.1].
    """
    return 0.5 * r**2 * (1.0 / chest_radius - 1.0 / insert_radius)


def apply_curvature_mismatch(model: ShotModel, params: dict[str, float]) -> None:
    """Add the gap profile of a chest more curved than the insert to ``gap0``."""
    r_chest = params["chest_radius_mm"] * 1e-3
    r_insert = float(model.info.get("insert_curvature_radius_m", INSERT_RADIUS_M))
    if not model.has_tissue or r_chest >= r_insert:
        return
    r = model.tx0[model.surf, 0]
    model.gap0 = model.gap0 + mismatch_gap_profile(r, r_chest, r_insert)


def pad_stiffness(area: np.ndarray, modulus: float, thickness: float) -> np.ndarray:
    """Per-node stiffness of a pad column, ``k = E A / t`` (N/m per radian) [A: uniaxial]."""
    return modulus * area / thickness


def apply_trauma_pad(model: ShotModel, params: dict[str, float]) -> None:
    """A soft pad of thickness t and compressive modulus E between insert and chest.

    Model [A]: the pad is a bed of independent uniaxial columns (a Winkler layer) in series with
    the body's contact penalty, ``1/k = 1/k_c + t/(E A)``; it has no mass and no tension; the
    insert sits on it, so the laminate is moved back by t and contact starts at once
    (``gap0 -= t``). Foam densification (bottoming out) is not modelled: the contact kernel
    is linear in the overlap, so the pad stays soft beyond its thickness (a bilinear contact
    slot would lift this; requested in docs/requests_effects.md).
    """
    t = params["thickness_mm"] * 1e-3
    if t <= 0.0 or not model.has_tissue:
        return
    e_pad = params["modulus_mpa"] * 1e6
    k_pad = pad_stiffness(surface_tributary_area(model), e_pad, t)
    model.kc = model.kc * k_pad / (model.kc + k_pad)
    model.gap0 = model.gap0 - t
    model.px0 = model.px0.copy()
    model.px0[:, 1] -= t
    model.px = model.px0.copy()
    refresh_contact(model)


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
    apply=apply_armor_body_gap,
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
    apply=apply_curvature_mismatch,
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
    apply=apply_trauma_pad,
)

EFFECTS = (ARMOR_BODY_GAP, CURVATURE_MISMATCH, TRAUMA_PAD)
