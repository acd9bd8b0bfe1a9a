"""The API's calls as data: what to send and how to read the answer, shared by ``Client`` and
``AsyncClient`` (which only differ in how they send). Each function returns a ``Call`` whose
``parse`` turns a 2xx response into the typed answer."""

from __future__ import annotations

import io
import json
import secrets
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any, Generic, Literal, TypeVar

import httpx
from pydantic import BaseModel

from .models import (
    Comparison,
    Job,
    JobPage,
    Measurement,
    Pareto,
    ResultSummary,
    Revision,
    Sensitivity,
    Study,
    Sweep,
)

T = TypeVar("T")
HistoriesAs = Literal["pandas", "numpy", "json"]
SpecLike = Mapping[str, Any] | BaseModel | str | Path
FileLike = str | Path | bytes | IO[bytes]


@dataclass
class Call(Generic[T]):
    method: str
    path: str
    parse: Callable[[httpx.Response], T]
    params: dict[str, Any] | None = None
    json: Any = None
    files: dict[str, Any] | None = None
    data: dict[str, Any] | None = None
    headers: dict[str, str] = field(default_factory=dict)


def new_idempotency_key() -> str:
    """A fresh key for one create: sent again unchanged with every retry of that request."""
    return f"babt-client-{secrets.token_hex(16)}"


def resource_id(ref: Any) -> str:
    """The id of a job (comparison, study, ...): the object itself, its id or its Location."""
    value = getattr(ref, "id", ref)
    if not isinstance(value, str) or not value:
        raise TypeError(f"expected a resource or its id, got {ref!r}")
    return value.rstrip("/").rsplit("/", 1)[-1]


def spec_dict(spec: SpecLike, name: str | None = None) -> dict[str, Any]:
    """A job spec as JSON: a mapping, a pydantic model (``solver.spec.JobSpec``) or a path to a
    JSON file; ``name`` replaces the spec's ``name``."""
    if isinstance(spec, str | Path):
        out = json.loads(Path(spec).read_text(encoding="utf-8"))
    elif isinstance(spec, BaseModel):
        out = spec.model_dump(mode="json", exclude_none=True)
    else:
        out = json.loads(json.dumps(dict(spec)))  # a deep copy that JSON can hold
    if not isinstance(out, dict):
        raise TypeError("a job spec is a JSON object")
    if name is not None:
        out["name"] = name
    return out


def _model(cls: type[BaseModel]) -> Callable[[httpx.Response], Any]:
    return lambda r: cls.model_validate(r.json())


def _idem(key: str | None) -> dict[str, str]:
    return {"Idempotency-Key": key or new_idempotency_key()}


def _drop_none(body: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in body.items() if v is not None}


# jobs


def submit(spec: SpecLike, *, name: str | None, idempotency_key: str | None) -> Call[Job]:
    return Call(
        "POST",
        "/v1/jobs",
        _model(Job),
        json=spec_dict(spec, name),
        headers=_idem(idempotency_key),
    )


def job(ref: Any) -> Call[Job]:
    return Call("GET", f"/v1/jobs/{resource_id(ref)}", _model(Job))


def jobs(
    *, status: str | None, name: str | None, limit: int | None, cursor: str | None
) -> Call[JobPage]:
    params = _drop_none({"status": status, "name": name, "limit": limit, "cursor": cursor})
    return Call("GET", "/v1/jobs", _model(JobPage), params=params)


def cancel(ref: Any) -> Call[Job]:
    return Call("DELETE", f"/v1/jobs/{resource_id(ref)}", _model(Job))


def result(ref: Any) -> Call[ResultSummary]:
    return Call("GET", f"/v1/jobs/{resource_id(ref)}/result", _model(ResultSummary))


def result_csv(ref: Any) -> Call[str]:
    return Call(
        "GET", f"/v1/jobs/{resource_id(ref)}/result", lambda r: r.text, params={"format": "csv"}
    )


def histories(
    ref: Any, *, channels: Sequence[str] | str | None, shot: int, as_: HistoriesAs
) -> Call[Any]:
    """``pandas``: a DataFrame indexed by ``time_s``, one column per channel (SI; missing
    samples NaN), units in ``df.attrs["units"]``; ``numpy``: ``{"time_s": array, channel:
    array}`` from the npz; ``json``: the JSON answer as it is."""
    if as_ not in ("pandas", "numpy", "json"):
        raise ValueError(f"as_ must be 'pandas', 'numpy' or 'json', not {as_!r}")
    names = channels.split(",") if isinstance(channels, str) else channels
    params: dict[str, Any] = {"shot": shot, "format": "npz" if as_ == "numpy" else "json"}
    if names:
        params["channels"] = ",".join(n.strip() for n in names if n.strip())
    parse = {"pandas": _histories_frame, "numpy": _histories_arrays, "json": _json}[as_]
    return Call("GET", f"/v1/jobs/{resource_id(ref)}/histories", parse, params=params)


def _json(r: httpx.Response) -> Any:
    return r.json()


def _histories_arrays(r: httpx.Response) -> dict[str, Any]:
    import numpy as np

    with np.load(io.BytesIO(r.content), allow_pickle=False) as npz:
        return {name: npz[name] for name in npz.files}


def _histories_frame(r: httpx.Response) -> Any:
    import numpy as np
    import pandas as pd

    body = r.json()
    columns = {
        name: np.array([np.nan if v is None else v for v in ch["values"]], dtype=float)
        for name, ch in body["channels"].items()
    }
    frame = pd.DataFrame(columns, index=pd.Index(body["time_s"], name="time_s", dtype=float))
    frame.attrs.update(
        units={name: ch["unit"] for name, ch in body["channels"].items()},
        shot=body.get("shot"),
        t0_s=body.get("t0_s"),
        dt_s=body.get("dt_s"),
    )
    return frame


def effects() -> Call[list[dict[str, Any]]]:
    return Call("GET", "/v1/effects", _json)


# measurements


def upload_measurement(
    file: FileLike,
    *,
    filename: str | None,
    mapping: Mapping[str, str] | None,
    name: str | None,
    format: str | None,
    idempotency_key: str | None,
) -> Call[Measurement]:
    """A file read into memory once, so that a retry sends the same bytes."""
    if isinstance(file, str | Path):
        content = Path(file).read_bytes()
        filename = filename or Path(file).name
    elif isinstance(file, bytes):
        content = file
    else:
        content = file.read()
        filename = filename or Path(str(getattr(file, "name", "upload"))).name
    form = _drop_none(
        {
            "mapping": json.dumps(dict(mapping)) if mapping is not None else None,
            "name": name,
            "format": format,
        }
    )
    return Call(
        "POST",
        "/v1/measurements",
        _model(Measurement),
        files={"file": (filename or "upload", content)},
        data=form,
        headers=_idem(idempotency_key),
    )


def measurement_from_channels(
    channels: Sequence[Mapping[str, Any]], *, name: str | None, idempotency_key: str | None
) -> Call[Measurement]:
    body = _drop_none({"name": name, "channels": [dict(c) for c in channels]})
    return Call(
        "POST", "/v1/measurements", _model(Measurement), json=body, headers=_idem(idempotency_key)
    )


def measurement(ref: Any) -> Call[Measurement]:
    return Call("GET", f"/v1/measurements/{resource_id(ref)}", _model(Measurement))


def delete(kind: str, ref: Any) -> Call[None]:
    return Call("DELETE", f"/v1/{kind}/{resource_id(ref)}", lambda r: None)


# comparisons


def create_comparison(
    measurement: Any,
    *,
    spec: SpecLike | None,
    job: Any,
    channels: Sequence[str] | None,
    windows: Any,
    shot: int | None,
    diagnose: bool | None,
    candidates: Sequence[str] | None,
    idempotency_key: str | None,
) -> Call[Comparison]:
    if (spec is None) == (job is None):
        raise ValueError("give either spec or job")
    body = _drop_none(
        {
            "measurement_id": resource_id(measurement),
            "spec": None if spec is None else spec_dict(spec),
            "job_id": None if job is None else resource_id(job),
            "channels": None if channels is None else list(channels),
            "windows": windows,
            "shot": shot,
            "diagnose": diagnose,
            "candidates": None if candidates is None else list(candidates),
        }
    )
    return Call(
        "POST", "/v1/comparisons", _model(Comparison), json=body, headers=_idem(idempotency_key)
    )


def comparison(ref: Any) -> Call[Comparison]:
    return Call("GET", f"/v1/comparisons/{resource_id(ref)}", _model(Comparison))


def comparison_plot(ref: Any, *, channel: str | None) -> Call[bytes]:
    params = _drop_none({"channel": channel})
    path = f"/v1/comparisons/{resource_id(ref)}/plot.png"
    return Call("GET", path, lambda r: r.content, params=params)


# studies


def create_study(
    measurement: Any,
    spec: SpecLike,
    *,
    name: str | None,
    channels: Sequence[str] | None,
    windows: Any,
    shot: int | None,
    idempotency_key: str | None,
) -> Call[Study]:
    body = _drop_none(
        {
            "measurement_id": resource_id(measurement),
            "spec": spec_dict(spec),
            "name": name,
            "channels": None if channels is None else list(channels),
            "windows": windows,
            "shot": shot,
        }
    )
    return Call("POST", "/v1/studies", _model(Study), json=body, headers=_idem(idempotency_key))


def study(ref: Any) -> Call[Study]:
    return Call("GET", f"/v1/studies/{resource_id(ref)}", _model(Study))


def add_revision(
    study_ref: Any,
    *,
    effects: Sequence[Mapping[str, Any]],
    spec_patch: Mapping[str, Any] | None,
    note: str | None,
    idempotency_key: str | None,
) -> Call[Revision]:
    body = _drop_none(
        {
            "effects": [dict(e) for e in effects],
            "spec_patch": None if spec_patch is None else dict(spec_patch),
            "note": note,
        }
    )
    path = f"/v1/studies/{resource_id(study_ref)}/revisions"
    return Call("POST", path, _model(Revision), json=body, headers=_idem(idempotency_key))


def revision(study_ref: Any, n: int) -> Call[Revision]:
    return Call("GET", f"/v1/studies/{resource_id(study_ref)}/revisions/{int(n)}", _model(Revision))


def error_history_png(study_ref: Any) -> Call[bytes]:
    path = f"/v1/studies/{resource_id(study_ref)}/error-history.png"
    return Call("GET", path, lambda r: r.content)


# sweeps

SweepTableAs = Literal["pandas", "csv", "json"]


def create_sweep(
    spec: SpecLike,
    *,
    axes: Sequence[Mapping[str, Any]],
    design: Mapping[str, Any],
    name: str | None,
    effects: Sequence[Mapping[str, Any]] | None,
    outputs: Sequence[str] | None,
    idempotency_key: str | None,
) -> Call[Sweep]:
    body = _drop_none(
        {
            "name": name,
            "spec": spec_dict(spec),
            "axes": [dict(a) for a in axes],
            "design": dict(design),
            "effects": None if effects is None else [dict(e) for e in effects],
            "outputs": None if outputs is None else list(outputs),
        }
    )
    return Call("POST", "/v1/sweeps", _model(Sweep), json=body, headers=_idem(idempotency_key))


def sweep(ref: Any) -> Call[Sweep]:
    return Call("GET", f"/v1/sweeps/{resource_id(ref)}", _model(Sweep))


def sweep_table(ref: Any, *, as_: SweepTableAs) -> Call[Any]:
    """``pandas``: one row per design indexed by ``design``, a column per axis path and per
    output pointer, then ``status`` and ``job_id``; ``csv``: FORMATS.md's sweep table CSV;
    ``json``: the sweep's ``rows``."""
    path = f"/v1/sweeps/{resource_id(ref)}"
    if as_ == "csv":
        return Call("GET", path, lambda r: r.text, params={"format": "csv"})
    if as_ == "json":
        return Call("GET", path, lambda r: r.json()["rows"])
    if as_ == "pandas":
        return Call("GET", path, _sweep_frame)
    raise ValueError(f"as_ must be 'pandas', 'csv' or 'json', not {as_!r}")


def _sweep_frame(r: httpx.Response) -> Any:
    import pandas as pd

    body = Sweep.model_validate(r.json())
    records = [
        {
            "design": row.design,
            **row.inputs,
            **row.outputs,
            "status": row.status,
            "job_id": row.job_id,
        }
        for row in body.rows
    ]
    columns = [*body.columns, "status", "job_id"]
    return pd.DataFrame.from_records(records, columns=columns).set_index("design")


def _pointers(items: Sequence[str] | str | None) -> str | None:
    if items is None:
        return None
    return items if isinstance(items, str) else ",".join(items)


def pareto(ref: Any, *, objectives: Sequence[str] | str | None) -> Call[Pareto]:
    params = _drop_none({"objectives": _pointers(objectives)})
    return Call("GET", f"/v1/sweeps/{resource_id(ref)}/pareto", _model(Pareto), params=params)


def sensitivity(ref: Any, *, output: str | None) -> Call[Sensitivity]:
    params = _drop_none({"output": output})
    path = f"/v1/sweeps/{resource_id(ref)}/sensitivity"
    return Call("GET", path, _model(Sensitivity), params=params)


def sweep_plot(
    ref: Any, kind: Literal["scatter", "pareto"], *, pointers: Sequence[str] | str | None
) -> Call[bytes]:
    """PNG: ``scatter`` (outputs against axes; ``pointers`` the outputs) or ``pareto``
    (``pointers`` the objectives)."""
    if kind not in ("scatter", "pareto"):
        raise ValueError(f"kind must be 'scatter' or 'pareto', not {kind!r}")
    key = "outputs" if kind == "scatter" else "objectives"
    params = _drop_none({key: _pointers(pointers)})
    path = f"/v1/sweeps/{resource_id(ref)}/plots/{kind}.png"
    return Call("GET", path, lambda r: r.content, params=params)


def cancel_sweep(ref: Any) -> Call[Sweep]:
    return Call("POST", f"/v1/sweeps/{resource_id(ref)}/cancel", _model(Sweep), json={})


def sweeps(*, limit: int | None, cursor: str | None) -> Call[list[Sweep]]:
    params = _drop_none({"limit": limit, "cursor": cursor})
    return Call(
        "GET",
        "/v1/sweeps",
        lambda r: [Sweep.model_validate(item) for item in r.json()["items"]],
        params=params,
    )
