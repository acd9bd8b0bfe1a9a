"""What /v1/comparisons takes and answers (API.md "Measurements, comparisons, studies")."""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field

from solver.spec import JobSpec
from solver.validation.channelset import MAX_CHANNELS

from ..fields import Text
from ..jobs.schemas import Status

Finite = Annotated[float, Field(allow_inf_nan=False)]
Window = tuple[Finite, Finite | None]
"""``[start_us, end_us]``, half-open; ``end_us`` null: to the end of the common span."""
Windows = (
    Annotated[list[Window], Field(max_length=32)]
    | Annotated[dict[Text, Window], Field(max_length=32)]
)


class ComparisonOptions(BaseModel):
    """What to compare: channels (default: every channel of the measurement), user windows on
    top of the stage windows, the shot of a sequence, and diagnosis."""

    model_config = ConfigDict(extra="forbid")

    channels: Annotated[list[Text], Field(min_length=1, max_length=MAX_CHANNELS)] | None = None
    windows: Windows | None = None
    shot: Annotated[int, Field(ge=1, le=20)] = 1
    diagnose: bool = False
    candidates: Annotated[list[Text], Field(min_length=1, max_length=64)] | None = None


class ComparisonIn(ComparisonOptions):
    measurement_id: Text
    spec: JobSpec | None = None
    job_id: Text | None = None


class ComparisonOut(BaseModel):
    id: str
    status: Status
    progress: float
    stage: str | None
    job_id: str
    measurement_id: str
    model_job_id: str | None
    created_at: str | None
    finished_at: str | None
    error: dict[str, Any] | None
    options: dict[str, Any]
    metrics: dict[str, Any] | None = None
    failures: list[dict[str, Any]] | None = None
    diagnosis: dict[str, Any] | None = None
    stage_windows_us: dict[str, Any] | None = None
    conventions: dict[str, Any] | None = None
    # a shot sequence compared as a whole (channels shot<k>.<channel>): its number of shots
    shots: int | None = None
