"""What the calibration stages share (``tools/calibrate.py``): the parameters searched, where
each lives in the preset files, its range from there, the unit-cube mapping, and solving a
paper set-up with the presets patched (``overrides``), never editing files.

The search runs over the unit cube mapped onto each parameter's ``min``/``max`` (log scale where
marked); ties copy a value into a second entry (cross-ply E2 = E1, one filling material).
"""

from __future__ import annotations

import contextlib
import copy
import json
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from solver import presets, simulate  # noqa: E402
from solver.spec import parse_spec  # noqa: E402

TARGETS = json.loads((ROOT / "solver" / "data" / "paper_targets.json").read_text())
SPECS = ROOT / "solver" / "data" / "paper_specs"
PRESETS = ROOT / "solver" / "presets"
SPEC_FILES = {
    "thorax": "paper_b1.json",
    "free_standing": "paper_free_standing.json",
    "filling_block": "paper_filling_block.json",
}
SEED = 1
FINE_MESH = 0.5  # the validation tests' "truth" mesh

# (preset kind, preset name, path to the entry, log-scale search); ties copy the value
ARMOUR = {
    "flow_stress_pa": ("projectiles", "type53_api", "parameters.flow_stress_pa", True),
    "momentum_flux_factor": (
        "projectiles", "type53_api", "parameters.momentum_flux_factor", False),
    "residual_length_fraction": (
        "projectiles", "type53_api", "parameters.residual_length_fraction", True),
    "conoid_half_angle_deg": ("materials", "sic", "parameters.conoid_half_angle_deg", False),
    "crack_speed_m_s": ("materials", "sic", "parameters.crack_speed_m_s", True),
    "drawin_flow_stress_pa": ("materials", "uhmwpe", "parameters.drawin_flow_stress_pa", True),
    "drawin_hardening_pa": ("materials", "uhmwpe", "parameters.drawin_hardening_pa", False),
    "delaminated_bending_factor": (
        "materials", "uhmwpe", "parameters.delaminated_bending_factor", True),
    "interlaminar_shear_strength_pa": (
        "materials", "uhmwpe", "parameters.interlaminar_shear_strength_pa", True),
    "g12_pa": ("materials", "uhmwpe", "parameters.g12_pa", True),
    "e1_pa": ("materials", "uhmwpe", "parameters.e1_pa", True),
    "g13_pa": ("materials", "uhmwpe", "parameters.g13_pa", True),
    "failure_strain": ("materials", "uhmwpe", "parameters.failure_strain", False),
}  # fmt: skip
FILLING = {
    "filling_g_pa": ("impact_sites", "filling_block", "tissues.filling.params.G", True),
}
SITE = ("impact_sites", "am50_right_anterior")
TISSUE = {
    "muscle_g_pa": (*SITE, "tissues.muscle.params.G", True),
    "lung_k0_pa": (*SITE, "tissues.lung.params.K0", True),
    "lung_mu_max": (*SITE, "tissues.lung.params.mu_max", False),
    "lung_eta_pa_s": (*SITE, "tissues.lung.params.eta", True),
    "heart_curve_scale": (*SITE, "tissues.heart.params.curve_scale", True),
    "sternum_inner_mm": (*SITE, "parameters.sternum_inner_mm", False),
    "sternum_outer_mm": (*SITE, "parameters.sternum_outer_mm", False),
    "outer_offset_mm": (*SITE, "parameters.outer_offset_mm", False),
}
TIES = {
    "e1_pa": [("materials", "uhmwpe", "parameters.e2_pa")],  # cross-ply: both directions alike
    "filling_g_pa": [(*SITE, "tissues.filling.params.G")],  # one filling material
}
ALL = {**ARMOUR, **FILLING, **TISSUE}


def _entry(data: dict, path: str) -> dict:
    node = data
    for key in path.split("."):
        node = node[key]
    return node


def bounds_of(name: str) -> tuple[float, float]:
    kind, preset, path, _ = ALL[name]
    e = _entry(presets.load(kind, preset), path)
    return float(e["min"]), float(e["max"])


def stored_value(name: str) -> float:
    kind, preset, path, _ = ALL[name]
    return float(_entry(presets.load(kind, preset), path)["value"])


def from_unit(names: list[str], z) -> dict[str, float]:
    """Map the unit cube onto each parameter's preset range (log or linear)."""
    out = {}
    for name, zi in zip(names, z, strict=True):
        lo, hi = bounds_of(name)
        out[name] = lo * (hi / lo) ** zi if ALL[name][3] else lo + (hi - lo) * zi
    return out


def to_unit(names: list[str], values: dict[str, float]) -> np.ndarray:
    """Inverse of ``from_unit`` (clipped to the cube)."""
    z = []
    for name in names:
        lo, hi = bounds_of(name)
        v = values[name]
        zi = math.log(v / lo) / math.log(hi / lo) if ALL[name][3] else (v - lo) / (hi - lo)
        z.append(min(1.0, max(0.0, zi)))
    return np.array(z)


@contextlib.contextmanager
def overrides(values: dict[str, float]):
    """Patch ``solver.presets.load`` so presets return ``values`` (and their ties)."""
    original = presets.load
    edits: dict[tuple[str, str], list[tuple[str, float]]] = {}
    for name, v in values.items():
        kind, preset, path, _ = ALL[name]
        for k, p, pa in [(kind, preset, path), *TIES.get(name, [])]:
            edits.setdefault((k, p), []).append((pa, float(v)))

    def patched(kind: str, name: str) -> dict:
        data = original(kind, name)
        for path, v in edits.get((kind, name), []):
            _entry(data, path)["value"] = v
        return data

    presets.load = patched  # type: ignore[assignment]
    try:
        yield
    finally:
        presets.load = original  # type: ignore[assignment]


def paper_spec(setup: str, **changes) -> dict:
    spec = json.loads((SPECS / SPEC_FILES[setup]).read_text())
    for section, vals in changes.items():
        spec[section] = {**spec.get(section, {}), **copy.deepcopy(vals)}
    return spec


def run(setup: str, values: dict[str, float], **changes):
    with overrides(values):
        return simulate(parse_spec(paper_spec(setup, **changes)))


def log(stage: str, found: dict) -> None:
    print(f"{stage}: {json.dumps(found, default=float)}", file=sys.stderr, flush=True)
