"""The contracts in docs/contracts/ against the code: they must name what the product has.

Every field of the job spec's models is in SPEC.md; every history channel and every summary
field of the three set-ups' results and of a two-shot sequence is in RESULT.md; every route of
the service is in API.md; every unit the measurement reader accepts is in FORMATS.md. A field,
channel, route or unit added to the code without its contract line fails here.
"""

from __future__ import annotations

import re
import types
import typing
from pathlib import Path

import pytest
from pydantic import BaseModel

from solver import parse_spec, simulate
from solver.spec import JobSpec

CONTRACTS = Path(__file__).resolve().parents[2] / "docs" / "contracts"
QUICK = {"t_end_us": 100.0, "mesh_scale": 2.0}  # every channel and field, few steps
SITES = ("am50_right_anterior", "free_standing_frame", "filling_block")


def _text(name: str) -> str:
    return (CONTRACTS / name).read_text()


def _models_in(annotation: typing.Any) -> tuple[type[BaseModel] | None, bool]:
    """The pydantic model inside an annotation (``X | None``, ``Annotated[list[X], ...]``) and
    whether it sits in a list."""
    origin = typing.get_origin(annotation)
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation, False
    if origin is list:
        model, _ = _models_in(typing.get_args(annotation)[0])
        return model, True
    if origin in (typing.Union, types.UnionType, typing.Annotated):
        for arg in typing.get_args(annotation):
            model, in_list = _models_in(arg)
            if model is not None:
                return model, in_list
    return None, False


def spec_fields(model: type[BaseModel] = JobSpec, prefix: str = "") -> list[tuple[str, str]]:
    """(dotted path, field name) of every field; a list of models is written ``path[]``."""
    out = []
    for name, field in model.model_fields.items():
        path = f"{prefix}{name}"
        sub, in_list = _models_in(field.annotation)
        if sub is None:
            out.append((path, name))
        elif in_list:
            out.append((f"{path}[]", name))
            out += [(f"{path}[].{p}", n) for p, n in spec_fields(sub, "")]
        else:
            out += spec_fields(sub, f"{path}.")
    return out


def test_every_spec_field_is_in_spec_md():
    text = _text("SPEC.md")
    missing = []
    for path, name in spec_fields():
        if "[]." in path:  # a list item's field: named in its list's row
            if not re.search(rf"`{re.escape(name)}`|\"{re.escape(name)}\"", text):
                missing.append(path)
        elif f"`{path}`" not in text and not re.search(rf"`{re.escape(path)}`?,", text):
            missing.append(path)
    assert missing == []


@pytest.fixture(scope="module")
def results():
    out = {}
    for site in SITES:
        spec = {"projectile": {"velocity_m_s": 872.1}, "impact_site": {"preset": site}}
        out[site] = simulate(parse_spec({**spec, "solver": QUICK}))
    shots = [{"velocity_m_s": 872.1}, {"velocity_m_s": 872.1, "offset_y_mm": 30.0}]
    out["sequence"] = simulate(
        parse_spec({"projectile": {"velocity_m_s": 872.1}, "shots": shots, "solver": QUICK})
    )
    return out


def test_every_channel_is_in_result_md(results):
    text = _text("RESULT.md")
    channels = {c for r in results.values() for c in r.histories[0].channels}
    assert sorted(c for c in channels if f"`{c}`" not in text) == []


def test_every_summary_field_is_in_result_md(results):
    text = _text("RESULT.md")
    missing = set()
    for result in results.values():
        for top, value in result.summary.items():
            if f"`/{top}" not in text:
                missing.add(f"/{top}")
            if top == "shots":
                value = value[-1]["shot"]  # what a later shot carries over
                top = "shot"
            if top in ("peaks", "fits") or not isinstance(value, dict):
                continue  # keyed by channel
            for key in value:
                word = key.removesuffix("_j") if top == "energy" else key
                if f"/{top}/{key}" not in text and not re.search(rf"\b({key}|{word})\b", text):
                    missing.add(f"/{top}/{key}")
    assert sorted(missing) == []


def test_every_route_is_in_api_md():
    from service.app import ROUTERS

    def norm(path: str) -> str:
        return re.sub(r"\{[^}]*\}", "{}", path)

    text = _text("API.md")
    documented = {
        (m, norm(p)) for m, p in re.findall(r"\b(GET|POST|DELETE|PUT|PATCH) (/[^\s`?]+)", text)
    }
    routes = {(m, norm(r.path)) for router in ROUTERS for r in router.routes for m in r.methods}
    assert sorted(routes - documented) == []


def test_every_accepted_unit_is_in_formats_md():
    from solver.validation.io.units import accepted_units

    text = _text("FORMATS.md").lower()
    missing = [
        u
        for u in accepted_units()
        if not re.search(rf"(?:^|[\s(]){re.escape(u)}(?=[\s,;.)]|$)", text)
    ]
    assert missing == []
