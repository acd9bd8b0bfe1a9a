"""The job spec of SPEC.md as pydantic v2 models, preset expansion and the canonical hash.

Rules live here, in one place: ranges, unknown fields, NaN and Inf, known preset and material
names, effect names and parameter ranges, shot offsets inside the insert. A spec's canonical
form is RFC 8785 JSON of the spec with presets expanded and ``name`` left out; its SHA-256
identifies the physics asked for.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Iterable
from typing import Annotated, Any, Literal

import rfc8785
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from . import presets
from .effect_declarations import declared
from .errors import SpecError

TISSUES = ("muscle", "filling", "sternum", "costal_cartilage", "ribs", "lung", "heart", "rib_cage")
RIB_CAGE = ("sternum", "costal_cartilage", "ribs")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)


def _one_of(names: Callable[[], Iterable[str]]) -> Callable[[dict[str, Any]], None]:
    """A field's JSON schema ``enum`` of ``names()``, read when the schema is made (the check
    itself is the field's validator; the schema only shows it)."""

    def extra(schema: dict[str, Any]) -> None:
        schema["enum"] = list(names())

    return extra


def _presets(kind: str) -> Callable[[dict[str, Any]], None]:
    return _one_of(lambda: presets.names(kind))


def _known(kind: str, name: str) -> str:
    if name not in presets.names(kind):
        raise ValueError(f"unknown preset '{name}'; known: {', '.join(presets.names(kind))}")
    return name


class Projectile(_Strict):
    preset: Annotated[str, Field(json_schema_extra=_presets("projectiles"))] = "type53_api"
    velocity_m_s: Annotated[float, Field(ge=1, le=2000)]
    obliquity_deg: Annotated[float, Field(ge=0, le=60)] = 0.0
    mass_g: Annotated[float, Field(ge=1, le=100)] | None = None
    diameter_mm: Annotated[float, Field(ge=4, le=20)] | None = None

    @field_validator("preset")
    @classmethod
    def _preset(cls, v: str) -> str:
        return _known("projectiles", v)


class Layer(_Strict):
    material: Annotated[str, Field(json_schema_extra=_presets("materials"))]
    thickness_mm: Annotated[float, Field(ge=0.1, le=100)]
    width_mm: Annotated[float, Field(gt=0, le=2000)]
    height_mm: Annotated[float, Field(gt=0, le=2000)]
    tile_mm: Annotated[float, Field(gt=0, le=2000)] | None = None

    @field_validator("material")
    @classmethod
    def _material(cls, v: str) -> str:
        if v not in presets.names("materials"):
            raise ValueError(
                f"unknown material '{v}'; known: {', '.join(presets.names('materials'))}"
            )
        return v


class Armor(_Strict):
    preset: Annotated[str, Field(json_schema_extra=_presets("armors"))] = "sic10_uhmwpe12"
    layers: Annotated[list[Layer], Field(min_length=1, max_length=10)] | None = None
    curvature_radius_mm: Annotated[float, Field(ge=100, le=10000)] | None = None
    standoff_mm: Annotated[float, Field(ge=0, le=50)] | None = None
    carrier_preload_n: Annotated[float, Field(ge=0, le=1000)] | None = None
    carrier_stiffness_n_mm: Annotated[float, Field(ge=0, le=1000)] | None = None

    @field_validator("preset")
    @classmethod
    def _preset(cls, v: str) -> str:
        return _known("armors", v)


class ImpactSite(_Strict):
    preset: Annotated[str, Field(json_schema_extra=_presets("impact_sites"))] = (
        "am50_right_anterior"
    )
    muscle_d0_mm: Annotated[float, Field(ge=5, le=100)] | None = None
    # VClocal from D_local filtered at this SAE J211 / ISO 6487 class (None: unfiltered)
    vc_filter_cfc: Literal[60, 180, 600, 1000] | None = None
    # the VClocal reading (PHYSICS.md 4): node-set means over r <= region radius, sampled by
    # the solver every vc_sample_us from vc_sample_phase_us
    vc_region_radius_mm: Annotated[float, Field(ge=0, le=30)] = 10.0
    vc_sample_us: Annotated[float, Field(ge=1, le=50)] = 10.0
    vc_sample_phase_us: Annotated[float, Field(ge=0, le=50)] = 0.0
    materials: (
        dict[
            Annotated[str, Field(json_schema_extra=_one_of(lambda: TISSUES))],
            Annotated[str, Field(json_schema_extra=_one_of(lambda: TISSUES[:-1]))],
        ]
        | None
    ) = None

    @field_validator("preset")
    @classmethod
    def _preset(cls, v: str) -> str:
        return _known("impact_sites", v)

    @field_validator("materials")
    @classmethod
    def _materials(cls, v: dict[str, str] | None) -> dict[str, str] | None:
        if v is None:
            return v
        for tissue, material in v.items():
            if tissue not in TISSUES:
                raise ValueError(f"unknown tissue '{tissue}'; known: {', '.join(TISSUES)}")
            if material not in TISSUES or material == "rib_cage":
                raise ValueError(
                    f"'{tissue}': unknown tissue material '{material}'; "
                    f"known: {', '.join(TISSUES[:-1])}"
                )
        return v


class EffectUse(_Strict):
    name: Annotated[str, Field(json_schema_extra=_one_of(lambda: sorted(declared())))]
    params: dict[str, float] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _known_effect(self) -> EffectUse:
        effects = declared()
        if self.name not in effects:
            known = ", ".join(sorted(effects)) or "none installed"
            raise ValueError(f"unknown effect '{self.name}'; known: {known}")
        by_param = {p.name: p for p in effects[self.name].params}
        for key, val in self.params.items():
            if key not in by_param:
                raise ValueError(f"effect '{self.name}' has no parameter '{key}'")
            p = by_param[key]
            if not p.min <= val <= p.max:
                raise ValueError(
                    f"effect '{self.name}' parameter '{key}' = {val} is outside "
                    f"[{p.min}, {p.max}] {p.unit}"
                )
        return self


class Shot(_Strict):
    velocity_m_s: Annotated[float, Field(ge=1, le=2000)]
    offset_x_mm: Annotated[float, Field(ge=-1000, le=1000)] = 0.0
    offset_y_mm: Annotated[float, Field(ge=-1000, le=1000)] = 0.0
    obliquity_deg: Annotated[float, Field(ge=0, le=60)] | None = None


class SolverSettings(_Strict):
    t_end_us: Annotated[float, Field(ge=100, le=5000)] = 1600.0
    output_interval_us: Annotated[float, Field(ge=0.1, le=100)] = 1.0
    q1: Annotated[float, Field(ge=0, le=5)] = 1.5
    q2: Annotated[float, Field(ge=0, le=5)] = 0.06
    tssfac: Annotated[float, Field(ge=0.1, le=1)] = 0.9
    mesh_scale: Annotated[float, Field(ge=0.25, le=4)] = 1.0
    # penalty scale s of the body contact, k = s M A / l (assembly.contact_arrays; LS-DYNA's
    # SLSFAC plays this part). An extension of SPEC.md. 0.5 is the baseline's value [A]; at
    # s = 2 the contact step 2 sqrt(m/k) equals the surface element's own l/c; above 4 the
    # contact's ledger drifts (docs/SOLVER.md, "Known limits", has what s moves)
    contact_penalty_scale: Annotated[float, Field(ge=0.05, le=4)] = 0.5
    # also solve at half the element size and report /convergence (PHYSICS.md 5.8)
    convergence_check: bool = False


class JobSpec(_Strict):
    """A job spec (SPEC.md). Fields left out take their preset's value on expansion."""

    name: Annotated[str, Field(max_length=200)] | None = None
    projectile: Projectile
    armor: Armor = Field(default_factory=Armor)
    impact_site: ImpactSite = Field(default_factory=ImpactSite)
    effects: Annotated[list[EffectUse], Field(max_length=32)] = Field(default_factory=list)
    shots: Annotated[list[Shot], Field(min_length=1, max_length=20)] | None = None
    solver: SolverSettings = Field(default_factory=SolverSettings)

    @model_validator(mode="after")
    def _cross_field_rules(self) -> JobSpec:
        names = [e.name for e in self.effects]
        if len(set(names)) != len(names):
            raise ValueError("effects: an effect may be named once")
        if self.shots:
            layers = expanded_layers(self)
            back = layers[-1]
            for k, shot in enumerate(self.shots):
                if abs(shot.offset_x_mm) > back["width_mm"] / 2 or abs(shot.offset_y_mm) > (
                    back["height_mm"] / 2
                ):
                    raise ValueError(
                        f"shots[{k}]: offset ({shot.offset_x_mm}, {shot.offset_y_mm}) mm lies "
                        f"outside the insert ({back['width_mm']} x {back['height_mm']} mm)"
                    )
        return self


def expanded_layers(spec: JobSpec) -> list[dict[str, Any]]:
    """The armour's layers, strike face first, from the spec or its preset."""
    if spec.armor.layers is not None:
        return [layer.model_dump() for layer in spec.armor.layers]
    return presets.load("armors", spec.armor.preset)["spec"]["layers"]


def parse_spec(data: dict[str, Any] | str | bytes) -> JobSpec:
    """Validate a spec from a dict or JSON text; raises ``SpecError`` naming the first bad field.

    JSON text is parsed with NaN and Infinity refused (Python's json accepts them).
    """
    if isinstance(data, str | bytes):
        try:
            data = json.loads(data, parse_constant=_refuse_constant)
        except ValueError as exc:
            raise SpecError("(body)", f"not valid JSON: {exc}") from None
    if not isinstance(data, dict):
        raise SpecError("(body)", "a spec is a JSON object")
    try:
        return JobSpec.model_validate(data)
    except ValidationError as exc:
        raise spec_error(exc) from None


def _refuse_constant(name: str) -> float:
    raise ValueError(f"{name} is not a JSON number")


def error_field(loc: tuple[Any, ...]) -> str:
    """Dotted field path of a pydantic error location: ``shots[2].velocity_m_s``."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out or "(body)"


def spec_error(exc: ValidationError) -> SpecError:
    """The first error of a pydantic ValidationError as a SpecError."""
    first = exc.errors()[0]
    msg = first["msg"]
    if first["type"] == "extra_forbidden":
        msg = "unknown field"
    return SpecError(error_field(tuple(first["loc"])), msg)


class _Expanded(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ExpandedProjectile(_Expanded):
    preset: str
    velocity_m_s: float
    obliquity_deg: float
    mass_g: float
    diameter_mm: float


class ExpandedLayer(_Expanded):
    material: str
    thickness_mm: float
    width_mm: float
    height_mm: float
    tile_mm: float | None = None


class ExpandedArmor(_Expanded):
    preset: str
    layers: list[ExpandedLayer]
    curvature_radius_mm: float | None
    standoff_mm: float
    carrier_preload_n: float
    carrier_stiffness_n_mm: float


class ExpandedImpactSite(_Expanded):
    preset: str
    muscle_d0_mm: float | None
    materials: dict[str, str]
    vc_region_radius_mm: float
    vc_sample_us: float
    vc_sample_phase_us: float
    vc_filter_cfc: int | None = None


class ExpandedEffect(_Expanded):
    name: str
    params: dict[str, float]


class ExpandedShot(_Expanded):
    velocity_m_s: float
    offset_x_mm: float
    offset_y_mm: float
    obliquity_deg: float


class ExpandedSpec(_Expanded):
    """A spec with every preset value written out: what the solver reads, and what is hashed."""

    projectile: ExpandedProjectile
    armor: ExpandedArmor
    impact_site: ExpandedImpactSite
    effects: list[ExpandedEffect]
    solver: SolverSettings
    shots: list[ExpandedShot] | None = None
    name: str | None = None

    def shot_list(self) -> list[ExpandedShot]:
        """The shots to run: the sequence, or the projectile's one shot at the impact point."""
        if self.shots:
            return list(self.shots)
        p = self.projectile
        return [ExpandedShot(velocity_m_s=p.velocity_m_s, offset_x_mm=0.0, offset_y_mm=0.0,
                             obliquity_deg=p.obliquity_deg)]  # fmt: skip

    def canonical(self) -> dict[str, Any]:
        """The hashed form: ``name`` left out, the CFC class and the shots only when asked."""
        out = self.model_dump(exclude={"name", "shots"})
        if self.impact_site.vc_filter_cfc is None:
            del out["impact_site"]["vc_filter_cfc"]
        if self.shots is not None:
            out["shots"] = [shot.model_dump() for shot in self.shots]
        return out


def expand(spec: JobSpec) -> ExpandedSpec:
    """The spec with every preset value written out (the form that is hashed), ``name`` kept."""
    proj = presets.load("projectiles", spec.projectile.preset)["spec"]
    armor = presets.load("armors", spec.armor.preset)["spec"]
    site = presets.load("impact_sites", spec.impact_site.preset)["spec"]
    p = spec.projectile
    return ExpandedSpec(
        projectile=ExpandedProjectile(
            preset=p.preset,
            velocity_m_s=p.velocity_m_s,
            obliquity_deg=p.obliquity_deg,
            mass_g=p.mass_g if p.mass_g is not None else proj["mass_g"],
            diameter_mm=p.diameter_mm if p.diameter_mm is not None else proj["diameter_mm"],
        ),
        armor=ExpandedArmor(
            preset=spec.armor.preset,
            layers=[ExpandedLayer(**layer) for layer in expanded_layers(spec)],
            curvature_radius_mm=(
                spec.armor.curvature_radius_mm
                if spec.armor.curvature_radius_mm is not None
                else armor["curvature_radius_mm"]
            ),
            standoff_mm=(
                spec.armor.standoff_mm
                if spec.armor.standoff_mm is not None
                else armor["standoff_mm"]
            ),
            carrier_preload_n=(
                spec.armor.carrier_preload_n
                if spec.armor.carrier_preload_n is not None
                else armor["carrier_preload_n"]
            ),
            carrier_stiffness_n_mm=(
                spec.armor.carrier_stiffness_n_mm
                if spec.armor.carrier_stiffness_n_mm is not None
                else armor["carrier_stiffness_n_mm"]
            ),
        ),
        impact_site=ExpandedImpactSite(
            preset=spec.impact_site.preset,
            muscle_d0_mm=(
                spec.impact_site.muscle_d0_mm
                if spec.impact_site.muscle_d0_mm is not None
                else site.get("muscle_d0_mm")
            ),
            materials=dict(spec.impact_site.materials or {}),
            vc_region_radius_mm=spec.impact_site.vc_region_radius_mm,
            vc_sample_us=spec.impact_site.vc_sample_us,
            vc_sample_phase_us=spec.impact_site.vc_sample_phase_us,
            vc_filter_cfc=spec.impact_site.vc_filter_cfc,
        ),
        effects=[_expanded_effect(e) for e in spec.effects],
        solver=spec.solver,
        shots=None
        if spec.shots is None
        else [
            ExpandedShot(
                velocity_m_s=s.velocity_m_s,
                offset_x_mm=s.offset_x_mm,
                offset_y_mm=s.offset_y_mm,
                obliquity_deg=s.obliquity_deg if s.obliquity_deg is not None else p.obliquity_deg,
            )
            for s in spec.shots
        ],
        name=spec.name,
    )


def _expanded_effect(use: EffectUse) -> ExpandedEffect:
    effect = declared()[use.name]
    params = {p.name: p.default for p in effect.params}
    params.update(use.params)
    return ExpandedEffect(name=use.name, params=params)


def canonical_json(spec: JobSpec) -> bytes:
    """RFC 8785 canonical JSON of the expanded spec without ``name``."""
    return rfc8785.dumps(expand(spec).canonical())


def spec_sha256(spec: JobSpec) -> str:
    """SHA-256 (hex) of the canonical form: the identity of the physics asked for."""
    return hashlib.sha256(canonical_json(spec)).hexdigest()


def with_effects(spec: JobSpec, effects: list[tuple[str, dict[str, float]]]) -> JobSpec:
    """A copy of ``spec`` with effects added or replaced by name (the CLI's ``--effect``)."""
    data = spec.model_dump(exclude_none=True)
    by_name = {e["name"]: e for e in data.get("effects", [])}
    for name, params in effects:
        by_name[name] = {"name": name, "params": params}
    data["effects"] = list(by_name.values())
    return parse_spec(data)


Setup = Literal["thorax", "free_standing", "filling_block"]
