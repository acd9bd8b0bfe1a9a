"""What /v1/sweeps takes and answers (API.md "Sweeps")."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from solver.spec import EffectUse, JobSpec

from ..fields import INT32_MAX, Text
from ..jobs.schemas import Status

Finite = Annotated[float, Field(allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]

DEFAULT_OUTPUTS = (
    "/bfd/peak_mm",
    "/vc_local/vc_max_m_s",
    "/vc_local/risk/p_ais4_plus",
    "/attenuation/sternum_back_to_front_pressure_pct",
    "/attenuation/costal_cartilage_pressure_attenuation_pct",
    "/attenuation/sternum_soft_tissue_back_to_front_pressure_pct",
    "/attenuation/costal_soft_tissue_back_to_front_pressure_pct",
    "/attenuation/right_lung_stress_attenuation_pct",
    "/attenuation/heart_stress_attenuation_pct",
    "/armor/areal_density_kg_m2",
    "/envelope/extrapolated",
)


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Range(_Strict):
    """``count`` evenly spaced values from min to max (a grid), or the interval (sampled)."""

    min: Finite
    max: Finite
    count: Annotated[int, Field(ge=2, le=1000)] | None = None

    @model_validator(mode="after")
    def _ordered(self) -> Range:
        if not self.max > self.min:
            raise ValueError(f"max ({self.max}) must be above min ({self.min})")
        return self


class Uniform(_Strict):
    kind: Literal["uniform"]
    low: Finite
    high: Finite

    @model_validator(mode="after")
    def _ordered(self) -> Uniform:
        if not self.high > self.low:
            raise ValueError(f"high ({self.high}) must be above low ({self.low})")
        return self


class Normal(_Strict):
    kind: Literal["normal"]
    mean: Finite
    sd: Positive


class Lognormal(_Strict):
    """The normal distribution of the logarithm: ``exp(mu + sigma z)``."""

    kind: Literal["lognormal"]
    mu: Finite
    sigma: Positive


Distribution = Annotated[Uniform | Normal | Lognormal, Field(discriminator="kind")]
AxisValue = Finite | Annotated[Text, Field(max_length=200)]


class Axis(_Strict):
    """A spec field (``armor.layers[1].thickness_mm``) and exactly one of values, a range or a
    distribution."""

    path: Annotated[Text, Field(min_length=1, max_length=200)]
    values: Annotated[list[AxisValue], Field(min_length=1, max_length=1000)] | None = None
    range: Range | None = None
    distribution: Distribution | None = None

    @model_validator(mode="after")
    def _one(self) -> Axis:
        given = [k for k in ("values", "range", "distribution") if getattr(self, k) is not None]
        if len(given) != 1:
            shown = ", ".join(given) if given else "none"
            raise ValueError(f"give exactly one of values, range or distribution (got {shown})")
        return self


class Design(_Strict):
    kind: Literal["grid", "latin_hypercube", "sobol"]
    n: Annotated[int, Field(ge=1, le=INT32_MAX)] | None = None
    seed: Annotated[int, Field(ge=0, le=2**32 - 1)] = 0


class SweepIn(_Strict):
    name: Annotated[Text, Field(max_length=200)] | None = None
    spec: JobSpec
    axes: Annotated[list[Axis], Field(min_length=1, max_length=8)]
    design: Design
    effects: Annotated[list[EffectUse], Field(max_length=32)] = Field(default_factory=list)
    outputs: Annotated[list[Text], Field(min_length=1, max_length=32)] = Field(
        default_factory=lambda: list(DEFAULT_OUTPUTS)
    )


class SweepRow(BaseModel):
    design: int
    inputs: dict[str, Any]
    outputs: dict[str, Any]
    status: Status
    job_id: str | None
    error: dict[str, Any] | None


class SweepSummary(BaseModel):
    id: str
    name: str | None
    status: Status
    progress: float
    designs_total: int
    designs_done: int
    designs_failed: int
    solves: int
    job_id: str
    created_at: str | None
    finished_at: str | None
    error: dict[str, Any] | None
    spec: dict[str, Any]
    axes: list[dict[str, Any]]
    design: dict[str, Any]
    effects: list[dict[str, Any]]
    outputs: list[str]


class SweepOut(SweepSummary):
    columns: list[str]
    rows: list[SweepRow]


class Objective(BaseModel):
    pointer: str
    sense: Literal["min", "max"]


class ParetoOut(BaseModel):
    objectives: list[Objective]
    designs_considered: int
    front: list[SweepRow]


class SobolIndex(BaseModel):
    S1: float | None
    S1_conf: float | None
    ST: float | None
    ST_conf: float | None


class SensitivityOut(BaseModel):
    output: str
    method: str
    n_base: int
    conf_level: float
    indices: dict[str, SobolIndex]
