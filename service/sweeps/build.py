"""A sweep request as designs and solves, every design's spec checked before anything is
stored: a bad axis, a bad design, or a design whose spec breaks a rule of SPEC.md is a 422
naming the field (the axis, with the design's index and values in the message).

Designs whose specs have the same hash (SPEC.md "Identity") share one solve.
"""

from __future__ import annotations

import copy
import json
from dataclasses import dataclass
from typing import Any

from solver.errors import SpecError
from solver.outputs.armor import spec_armor_outputs
from solver.spec import JobSpec, parse_spec, spec_sha256

from ..fields import field_problem
from ..problems import Problem
from . import designs as designs_mod
from . import paths
from .schemas import SweepIn

_NAME_ROOM = 188  # a design's spec name is "<sweep name> #<design>", at most 200 characters


@dataclass
class Built:
    """What is stored: the base spec (with the indexed lists written out), the request's axes,
    design and outputs as JSON, per design its inputs and solve, per solve its spec."""

    base: dict[str, Any]
    axes: list[dict[str, Any]]
    design: dict[str, Any]
    effects: list[dict[str, Any]]
    outputs: list[str]
    designs: list[dict[str, Any]]
    solves: list[dict[str, Any]]
    numeric_axes: list[bool]


def _check_outputs(outputs: list[str]) -> None:
    seen: set[str] = set()
    for i, pointer in enumerate(outputs):
        try:
            paths.check_pointer(pointer)
        except paths.PathError as exc:
            raise field_problem(f"outputs[{i}]", str(exc)) from None
        if pointer in seen:
            raise field_problem(f"outputs[{i}]", f"'{pointer}' is named twice")
        seen.add(pointer)


def _with_effects(base: dict[str, Any], body: SweepIn) -> dict[str, Any]:
    seen: set[str] = set()
    for i, use in enumerate(body.effects):
        if use.name in seen:
            raise field_problem(
                f"effects[{i}].name", f"effect '{use.name}' is named twice; give each effect once"
            )
        seen.add(use.name)
    if not body.effects:
        return base
    by_name = {e["name"]: e for e in base.get("effects") or [] if isinstance(e, dict)}
    for use in body.effects:
        by_name[use.name] = use.model_dump(mode="json")
    return {**base, "effects": list(by_name.values())}


def _design_problem(
    d: int, point: list[Any], axes: list[dict[str, Any]], exc: SpecError
) -> Problem:
    shown = ", ".join(f"{a['path']} = {json.dumps(v)}" for a, v in zip(axes, point, strict=True))
    where = next(
        (
            f"axes[{i}]"
            for i, a in enumerate(axes)
            if exc.field == a["path"] or exc.field.startswith(a["path"] + ".")
        ),
        "axes",
    )
    message = f"design {d} ({shown}) breaks a rule of the spec: {exc.field}: {exc.message}"
    return Problem(
        422,
        f"{where}: {message}",
        slug="validation-error",
        errors=[{"field": where, "message": message}],
        design=d,
    )


def _derived(spec: JobSpec, outputs: list[str]) -> dict[str, Any]:
    wanted = [p for p in outputs if paths.parse_pointer(p)[0] in paths.DERIVED_PARTS]
    if not wanted:
        return {}
    computed = spec_armor_outputs(spec)
    return {p: paths.read_pointer(computed, p) for p in wanted}


def build(body: SweepIn) -> Built:
    """The request's designs and solves; a Problem (422) naming the field when one is bad."""
    _check_outputs(body.outputs)
    axes = [a.model_dump(mode="json", exclude_none=True) for a in body.axes]
    parsed: list[list[paths.Segment]] = []
    numeric: list[bool] = []
    for i, axis in enumerate(axes):
        try:
            segments, is_number = paths.check_path(axis["path"])
        except paths.PathError as exc:
            raise field_problem(f"axes[{i}].path", str(exc)) from None
        if axis["path"] in (a["path"] for a in axes[:i]):
            raise field_problem(f"axes[{i}].path", f"'{axis['path']}' is given twice")
        if not is_number and "values" not in axis:
            raise field_problem(
                f"axes[{i}]", f"'{axis['path']}' is a text field: give its values, not a range"
            )
        if is_number and "values" in axis:
            for j, v in enumerate(axis["values"]):
                if isinstance(v, str):
                    raise field_problem(
                        f"axes[{i}].values[{j}]", f"'{axis['path']}' is a number field"
                    )
        parsed.append(segments)
        numeric.append(is_number)
    base = paths.prepare_base(body.spec.model_dump(mode="json", exclude_unset=True), parsed)
    for i, (axis, segments) in enumerate(zip(axes, parsed, strict=True)):
        try:
            paths.check_indices(base, axis["path"], segments)
        except paths.PathError as exc:
            raise field_problem(f"axes[{i}].path", str(exc)) from None
    base = _with_effects(base, body)
    try:
        parse_spec(base)
    except SpecError as exc:
        raise field_problem(exc.field, f"the base spec with the effects: {exc.message}") from None
    design = body.design.model_dump(mode="json", exclude_none=True)
    try:
        points = designs_mod.points(axes, design)
    except designs_mod.DesignError as exc:
        raise field_problem(exc.field, exc.message) from None
    prefix = (body.name or "sweep")[:_NAME_ROOM]
    solves: list[dict[str, Any]] = []
    rows: list[dict[str, Any]] = []
    by_hash: dict[str, int] = {}
    by_text: dict[str, int] = {}
    for d, point in enumerate(points):
        spec = copy.deepcopy(base)
        for segments, value in zip(parsed, point, strict=True):
            paths.set_path(spec, segments, value)
        text = json.dumps(spec, sort_keys=True)
        k = by_text.get(text)
        if k is None:
            try:
                checked = parse_spec(spec)
            except SpecError as exc:
                raise _design_problem(d, point, axes, exc) from None
            digest = spec_sha256(checked)
            k = by_hash.get(digest)
            if k is None:
                k = by_hash[digest] = len(solves)
                solves.append(
                    {
                        "spec": {**spec, "name": f"{prefix} #{d}"},
                        "spec_sha256": digest,
                        "derived": _derived(checked, body.outputs),
                    }
                )
            by_text[text] = k
        rows.append(
            {"inputs": {a["path"]: v for a, v in zip(axes, point, strict=True)}, "solve": k}
        )
    return Built(
        base=base,
        axes=axes,
        design=design,
        effects=[e.model_dump(mode="json") for e in body.effects],
        outputs=list(body.outputs),
        designs=rows,
        solves=solves,
        numeric_axes=numeric,
    )
