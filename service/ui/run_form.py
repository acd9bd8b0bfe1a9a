"""The Run page's form: its fields from a spec and the effect catalog, and a spec from its
values. A value that is not a number, or that breaks a rule of SPEC.md, is an error naming its
field (the spec's own field name) shown beside the form, never a 500."""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from functools import cache
from importlib import resources
from typing import Any

from solver import presets
from solver.effects import catalog
from solver.errors import SpecError
from solver.spec import JobSpec, parse_spec

CASES = {
    "paper_b1": ("the paper's case: AM50 right anterior thorax", "paper_b1.json"),
    "paper_free_standing": ("the paper's BFD test: the insert alone", "paper_free_standing.json"),
    "paper_filling_block": (
        "the paper's indentation test: filling block",
        "paper_filling_block.json",
    ),
}
"""The paper's specs the form can start from (shipped in ``solver/data/paper_specs``)."""
NUMBERS: tuple[tuple[str, str, str, float, float, float], ...] = (
    # form name, spec field, label, min, max, step
    ("velocity_m_s", "projectile.velocity_m_s", "Velocity [m/s]", 1, 2000, 0.1),
    ("obliquity_deg", "projectile.obliquity_deg", "Obliquity [deg]", 0, 60, 0.1),
    ("vc_sample_phase_us", "impact_site.vc_sample_phase_us", "VC first sample [us]", 0, 50, 1),
    ("t_end_us", "solver.t_end_us", "Simulated time [us]", 100, 5000, 10),
    ("mesh_scale", "solver.mesh_scale", "Mesh scale (element size x)", 0.25, 4, 0.05),
)
SOLVER_DEFAULTS = {"t_end_us": 1600.0, "mesh_scale": 1.0}


@cache
def case_spec(case: str) -> dict[str, Any]:
    file = CASES[case][1]
    text = resources.files("solver").joinpath("data", "paper_specs", file).read_text("utf-8")
    return dict(json.loads(text))


def effects_catalog() -> list[dict[str, Any]]:
    """The effects a run may name, with their parameters' units, defaults and ranges."""
    return [
        {
            "name": e.name,
            "summary": e.summary,
            "kind": e.kind,
            "params": [
                {"name": p.name, "unit": p.unit, "default": p.default, "min": p.min, "max": p.max}
                for p in e.params
            ],
        }
        for e in catalog().values()
    ]


@dataclass
class RunForm:
    """The form's values (as typed) and its errors by form field name."""

    values: dict[str, str] = field(default_factory=dict)
    effects: dict[str, dict[str, str]] = field(default_factory=dict)
    errors: dict[str, str] = field(default_factory=dict)

    @property
    def error_list(self) -> list[tuple[str, str]]:
        return list(self.errors.items())


def choices() -> dict[str, tuple[str, ...]]:
    return {
        "projectile": presets.names("projectiles"),
        "armor": presets.names("armors"),
        "impact_site": presets.names("impact_sites"),
    }


def from_spec(spec: dict[str, Any]) -> RunForm:
    """The form filled in with ``spec``'s values."""
    proj = spec.get("projectile") or {}
    site = spec.get("impact_site") or {}
    solver = spec.get("solver") or {}
    values = {
        "name": str(spec.get("name") or ""),
        "projectile": str(proj.get("preset") or "type53_api"),
        "armor": str((spec.get("armor") or {}).get("preset") or "sic10_uhmwpe12"),
        "impact_site": str(site.get("preset") or "am50_right_anterior"),
        "velocity_m_s": _shown(proj.get("velocity_m_s", 872.1)),
        "obliquity_deg": _shown(proj.get("obliquity_deg", 0)),
        "vc_sample_phase_us": _shown(site.get("vc_sample_phase_us", 0)),
        "t_end_us": _shown(solver.get("t_end_us", SOLVER_DEFAULTS["t_end_us"])),
        "mesh_scale": _shown(solver.get("mesh_scale", SOLVER_DEFAULTS["mesh_scale"])),
    }
    effects = {
        str(e["name"]): {k: _shown(v) for k, v in (e.get("params") or {}).items()}
        for e in spec.get("effects") or []
        if isinstance(e, dict) and "name" in e
    }
    return RunForm(values=values, effects=effects)


def solver_note(spec: dict[str, Any] | None) -> str:
    """The solver settings of a spec that differ from the defaults (``t_end 200 us, mesh
    scale 2``): what tells a shortened run from the full one in the job list."""
    solver = (spec or {}).get("solver") or {}
    notes = []
    if solver.get("t_end_us", SOLVER_DEFAULTS["t_end_us"]) != SOLVER_DEFAULTS["t_end_us"]:
        notes.append(f"t_end {_shown(solver['t_end_us'])} us")
    if solver.get("mesh_scale", SOLVER_DEFAULTS["mesh_scale"]) != SOLVER_DEFAULTS["mesh_scale"]:
        notes.append(f"mesh scale {_shown(solver['mesh_scale'])}")
    return ", ".join(notes)


def _shown(value: Any) -> str:
    return f"{value:g}" if isinstance(value, int | float) else str(value)


def _number(form: RunForm, name: str, text: str) -> float | None:
    try:
        value = float(text)
    except ValueError:
        form.errors[name] = f"'{text}' is not a number"
        return None
    if value != value or value in (float("inf"), float("-inf")):
        form.errors[name] = "must be a finite number"
        return None
    return value


def read(data: Any) -> tuple[RunForm, JobSpec | None]:
    """The form's values from the posted ``data`` (a form multidict) and, when every value is
    good, the spec they make; else the errors by field."""
    form = RunForm()
    for key in ("name", "projectile", "armor", "impact_site"):
        form.values[key] = str(data.get(key) or "").strip()
    numbers: dict[str, float | None] = {}
    for name, _spec_field, _label, *_ in NUMBERS:
        text = str(data.get(name) or "").strip()
        form.values[name] = text
        numbers[name] = _number(form, name, text) if text else None
    if numbers["velocity_m_s"] is None and "velocity_m_s" not in form.errors:
        form.errors["velocity_m_s"] = "required"
    effects = []
    known = {e["name"]: e for e in effects_catalog()}
    for name in data.getlist("effect"):
        if name not in known:
            form.errors[f"effect.{name}"] = f"no effect '{name}' in the catalog"
            continue
        params: dict[str, float] = {}
        form.effects[name] = {}
        for p in known[name]["params"]:
            key = f"param.{name}.{p['name']}"
            text = str(data.get(key) or "").strip()
            form.effects[name][p["name"]] = text
            if text:
                value = _number(form, key, text)
                if value is not None:
                    params[p["name"]] = value
        effects.append({"name": name, "params": params})
    if form.errors:
        return form, None
    spec: dict[str, Any] = {
        "projectile": {
            "preset": form.values["projectile"],
            "velocity_m_s": numbers["velocity_m_s"],
        },
        "armor": {"preset": form.values["armor"]},
        "impact_site": {"preset": form.values["impact_site"]},
        "effects": effects,
        "solver": {},
    }
    if form.values["name"]:
        spec["name"] = form.values["name"]
    if numbers["obliquity_deg"] is not None:
        spec["projectile"]["obliquity_deg"] = numbers["obliquity_deg"]
    if numbers["vc_sample_phase_us"] is not None:
        spec["impact_site"]["vc_sample_phase_us"] = numbers["vc_sample_phase_us"]
    for key in ("t_end_us", "mesh_scale"):
        if numbers[key] is not None:
            spec["solver"][key] = numbers[key]
    try:
        return form, parse_spec(spec)
    except SpecError as exc:
        form.errors[_form_field(exc.field, [e["name"] for e in effects])] = exc.message
        return form, None


def _form_field(spec_field: str, effect_names: list[str]) -> str:
    """The form field of a spec field (``projectile.velocity_m_s`` -> ``velocity_m_s``,
    ``effects[0]...`` -> ``effect.<its name>``); another stays as the spec names it."""
    match = re.match(r"effects\[(\d+)\]", spec_field)
    if match and int(match.group(1)) < len(effect_names):
        return f"effect.{effect_names[int(match.group(1))]}"
    for name, spec_field_of, *_ in NUMBERS:
        if spec_field == spec_field_of:
            return name
    for key in ("projectile", "armor", "impact_site"):
        if spec_field == f"{key}.preset":
            return key
    return spec_field
