"""The armour's areal density and whether a shot's inputs lie inside the calibrated envelope.

Areal density (RESULT.md ``/armor``): the mass of armour over a unit of its face,

    rho_A = sum_i t_i rho_i    [kg/m^2]

with ``t_i`` layer i's thickness [m] and ``rho_i`` its material's ``density_kg_m3`` from
``solver/presets/materials/<material>.json``.

Calibrated envelope (RESULT.md ``/envelope``): the inputs the presets were calibrated over.
Every calibration record in the presets (``"calibrated"`` beside a value, ``tools/calibrate.py``)
was fitted on the paper's set-ups, ``solver/data/paper_specs/*.json``: one velocity and one
armour (the ``sic10_uhmwpe12`` preset's two layers). The tissue stage also ran the paper's
trend checks (a faster bullet, a thicker backing; the ``checks`` of the impact site's records),
which widen the envelope to the velocity and backing thickness of those checks
(``TREND_CHECKS``). So, per input:

    velocity:   v_min <= v <= v_max over the paper specs' velocities and the trend checks'
    layer i:    t_min(i) <= t_i <= t_max(i) over the same, for the strike face (i = 0) and the
                backing (the last layer); a layer between them has no calibrated counterpart
    material:   the material the calibrated armour has at that position

An input outside is an extrapolation of the calibration; ``extrapolated`` is true when any is.
Plain Python and NumPy: no solver state is read, only the spec's numbers and the presets.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from functools import cache
from importlib import resources
from typing import Any

import numpy as np

from .. import presets

TREND_CHECKS: dict[str, float] = {"velocity_m_s": 950.0, "backing_thickness_mm": 16.0}
"""The tissue stage's trend checks (``tools/calibration_tissue.py``: a 950 m/s shot and a 16 mm
backing on the paper's case), recorded as passed in the impact site's calibration records."""

ENVELOPE_SOURCE = (
    "the paper's set-ups (solver/data/paper_specs: velocity and the sic10_uhmwpe12 armour's "
    "layers, on which every calibration record of the presets was fitted) and the tissue "
    "calibration's trend checks (950 m/s, a 16 mm backing)"
)
_REL_TOL = 1e-9


@cache
def material_density_kg_m3(material: str) -> float:
    """``density_kg_m3`` of the material preset (KeyError for an unknown material)."""
    return float(presets.value(presets.load("materials", material)["parameters"]["density_kg_m3"]))


def areal_density(layers: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """RESULT.md ``/armor``: ``rho_A = sum_i t_i rho_i`` [kg/m^2] over ``layers`` (each with
    ``material`` and ``thickness_mm``, strike face first), with each layer's share."""
    thickness_m = np.array([float(layer["thickness_mm"]) * 1e-3 for layer in layers])
    density = np.array([material_density_kg_m3(str(layer["material"])) for layer in layers])
    per_layer = thickness_m * density
    return {
        "areal_density_kg_m2": float(per_layer.sum()),
        "thickness_mm": float(thickness_m.sum() * 1e3),
        "layers": [
            {
                "material": str(layer["material"]),
                "thickness_mm": float(layer["thickness_mm"]),
                "density_kg_m3": float(rho),
                "areal_density_kg_m2": float(a),
            }
            for layer, rho, a in zip(layers, density, per_layer, strict=True)
        ],
        "density_source": "density_kg_m3 of solver/presets/materials/<material>.json",
    }


def _paper_specs() -> list[dict[str, Any]]:
    folder = resources.files("solver").joinpath("data", "paper_specs")
    return [
        json.loads(p.read_text())
        for p in sorted(folder.iterdir(), key=lambda p: p.name)
        if p.name.endswith(".json")
    ]


def _spec_layers(spec: Mapping[str, Any]) -> list[dict[str, Any]]:
    armor = spec.get("armor") or {}
    if armor.get("layers"):
        return [dict(layer) for layer in armor["layers"]]
    return list(presets.load("armors", armor.get("preset", "sic10_uhmwpe12"))["spec"]["layers"])


@cache
def calibrated_envelope() -> dict[str, Any]:
    """The envelope the presets were calibrated over (module docstring): ``velocity_m_s``
    ``[min, max]``; ``strike_face`` and ``backing`` each ``{"material", "thickness_mm":
    [min, max]}``; ``layers``, the number of layers calibrated."""
    velocities: list[float] = [TREND_CHECKS["velocity_m_s"]]
    strike: dict[str, Any] = {}
    backing: dict[str, Any] = {}
    counts: set[int] = set()
    for spec in _paper_specs():
        velocities.append(float(spec["projectile"]["velocity_m_s"]))
        velocities += [float(s["velocity_m_s"]) for s in spec.get("shots") or []]
        layers = _spec_layers(spec)
        counts.add(len(layers))
        for role, layer in ((strike, layers[0]), (backing, layers[-1])):
            role.setdefault("material", str(layer["material"]))
            role.setdefault("thickness", []).append(float(layer["thickness_mm"]))
    backing["thickness"].append(TREND_CHECKS["backing_thickness_mm"])
    return {
        "velocity_m_s": [min(velocities), max(velocities)],
        "strike_face": {"material": strike["material"],
                        "thickness_mm": [min(strike["thickness"]), max(strike["thickness"])]},
        "backing": {"material": backing["material"],
                    "thickness_mm": [min(backing["thickness"]), max(backing["thickness"])]},
        "layers": sorted(counts),
        "source": ENVELOPE_SOURCE,
    }  # fmt: skip


def _inside(value: float, lo: float, hi: float) -> bool:
    tol = _REL_TOL * max(abs(lo), abs(hi), 1.0)
    return bool(lo - tol <= value <= hi + tol)


def _range_entry(value: float, bounds: Sequence[float], unit: str) -> dict[str, Any]:
    lo, hi = float(bounds[0]), float(bounds[1])
    return {
        "value": float(value),
        "unit": unit,
        "range": [lo, hi],
        "inside": _inside(value, lo, hi),
    }


def envelope(velocity_m_s: float, layers: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """RESULT.md ``/envelope``: for the shot's velocity and each layer's thickness and material,
    the calibrated range (or material) and whether the input lies inside; ``extrapolated`` when
    any input lies outside."""
    env = calibrated_envelope()
    inputs: dict[str, dict[str, Any]] = {
        "projectile.velocity_m_s": _range_entry(velocity_m_s, env["velocity_m_s"], "m/s")
    }
    inputs["armor.layers"] = {
        "value": len(layers),
        "calibrated": env["layers"],
        "inside": len(layers) in env["layers"],
    }
    last = len(layers) - 1
    for i, layer in enumerate(layers):
        role = env["strike_face"] if i == 0 else env["backing"] if i == last else None
        where = f"armor.layers[{i}]"
        material = str(layer["material"])
        if role is None:  # between strike face and backing: no layer was calibrated there
            inputs[f"{where}.thickness_mm"] = {
                "value": float(layer["thickness_mm"]), "unit": "mm", "range": None,
                "inside": False,
            }  # fmt: skip
            inputs[f"{where}.material"] = {"value": material, "calibrated": None, "inside": False}
            continue
        inputs[f"{where}.thickness_mm"] = _range_entry(
            float(layer["thickness_mm"]), role["thickness_mm"], "mm"
        )
        inputs[f"{where}.material"] = {
            "value": material,
            "calibrated": role["material"],
            "inside": material == role["material"],
        }
    outside = sorted(k for k, v in inputs.items() if not v["inside"])
    return {
        "extrapolated": bool(outside),
        "outside": outside,
        "inputs": inputs,
        "calibrated_layers": env["layers"],
        "source": env["source"],
    }


def armor_outputs(velocity_m_s: float, layers: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """``{"armor": areal_density(layers), "envelope": envelope(velocity_m_s, layers)}``."""
    return {"armor": areal_density(layers), "envelope": envelope(velocity_m_s, layers)}


def spec_armor_outputs(spec: Any) -> dict[str, Any]:
    """``armor_outputs`` of a job spec (``solver.spec.JobSpec``) for its first shot: the
    armour's layers (the spec's, or its preset's) and the first shot's velocity."""
    from ..spec import expanded_layers

    velocity = spec.shots[0].velocity_m_s if spec.shots else spec.projectile.velocity_m_s
    return armor_outputs(float(velocity), expanded_layers(spec))
