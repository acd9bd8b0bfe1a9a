"""Effects at the insert-chest interface: air gap, curvature mismatch, trauma pad.

All three act on the contact arrays of the built model (``kernels.contact``): ``gap0`` (the
initial gap subtracted from the overlap of each tissue surface node), the penalty stiffness
``kc`` and its dashpot ``cc``; the trauma pad also moves the laminate back by its thickness.
The baseline has the insert in full contact with the chest (PHYSICS.md 2.4).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..assembly import ShotModel
from ..effect_declarations import contact as declared
from .model_edits import refresh_contact, surface_tributary_area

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
    slot would lift this; docs/SOLVER.md, known limits).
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


ARMOR_BODY_GAP = replace(declared.ARMOR_BODY_GAP, apply=apply_armor_body_gap)

CURVATURE_MISMATCH = replace(declared.CURVATURE_MISMATCH, apply=apply_curvature_mismatch)

TRAUMA_PAD = replace(declared.TRAUMA_PAD, apply=apply_trauma_pad)

EFFECTS = (ARMOR_BODY_GAP, CURVATURE_MISMATCH, TRAUMA_PAD)
