"""What /v1/measurements takes (JSON channels) and answers."""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field

from solver.validation.channelset import MAX_SAMPLES

from ..fields import Text

Finite = Annotated[float, Field(allow_inf_nan=False)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class ChannelIn(_Strict):
    """One channel: SI or any accepted unit (FORMATS.md); ``null`` values are missing samples."""

    name: Annotated[str, Field(min_length=1, max_length=80)]
    unit: Annotated[Text, Field(max_length=16)]
    time_s: Annotated[list[Finite], Field(min_length=2, max_length=MAX_SAMPLES)]
    values: Annotated[list[Finite | None], Field(min_length=2, max_length=MAX_SAMPLES)]
    cfc: Annotated[float, Field(gt=0, allow_inf_nan=False)] | None = None
    sigma: Annotated[float, Field(ge=0, allow_inf_nan=False)] | None = None
    """Noise standard deviation, in ``unit`` (as in the CSV's ``# sigma`` line)."""


class MeasurementJsonIn(_Strict):
    """Channels, scalar results (FORMATS.md "Scalar results"), or both."""

    name: Annotated[Text, Field(max_length=200)] | None = None
    channels: Annotated[list[ChannelIn], Field(min_length=1)] | None = None
    scalars: Annotated[list[dict[str, Any]], Field(min_length=1, max_length=256)] | None = None


class MeasurementOut(BaseModel):
    id: str
    name: str | None
    format: str
    source_filename: str | None
    sha256: str
    created_at: str | None
    channels: list[dict[str, Any]]
    scalars: list[dict[str, Any]] = []
