"""Axis paths into a spec (``armor.layers[1].thickness_mm``) and result pointers
(``/bfd/peak_mm``): parsing, checking against the spec's fields, reading and writing.

A path is checked against ``solver.spec.JobSpec``'s fields, so a misspelt field is refused with
the names it could have been; a leaf must be a number or a text (a whole object, a map or a
list is not an axis). A path into ``armor.layers[i]`` of a spec that names only its armour
preset takes the preset's layers first (the expanded spec, and so its hash, is the same).
"""

from __future__ import annotations

import copy
import re
import types
import typing
from typing import Any

from pydantic import BaseModel

from solver import presets
from solver.spec import JobSpec

_SEGMENT = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d{1,4})\])?$")
NOT_AXES = ("name", "effects")
SUMMARY_PARTS = (
    "armor",
    "attenuation",
    "bfd",
    "convergence",
    "energy",
    "envelope",
    "fits",
    "group",
    "mesh_quality",
    "peaks",
    "provenance",
    "setup",
    "shot",
    "shots",
    "stages",
    "vc_local",
)
"""The summary's top-level parts (RESULT.md) an output pointer may start with."""
DERIVED_PARTS = ("armor", "envelope")
"""Parts computed from the spec alone (``solver.outputs.armor``)."""

Segment = tuple[str, int | None]


class PathError(ValueError):
    """A path that names no field of a spec (the message says why)."""


def parse_path(path: str) -> list[Segment]:
    """``a.b[2].c`` as ``[("a", None), ("b", 2), ("c", None)]``; PathError when malformed."""
    parts = path.split(".")
    out: list[Segment] = []
    for part in parts:
        m = _SEGMENT.match(part)
        if m is None:
            raise PathError(
                f"'{path}' is not a field path (names joined by '.', list entries as "
                "'layers[1]', e.g. 'armor.layers[1].thickness_mm')"
            )
        out.append((m.group(1), None if m.group(2) is None else int(m.group(2))))
    return out


def _unwrap(annotation: Any) -> Any:
    """The annotation without ``None`` in a union (``X | None`` is X) and without
    ``Annotated`` metadata."""
    origin = typing.get_origin(annotation)
    if origin is typing.Annotated:
        return _unwrap(typing.get_args(annotation)[0])
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        return _unwrap(args[0]) if len(args) == 1 else annotation
    return annotation


def _is_model(annotation: Any) -> bool:
    return isinstance(annotation, type) and issubclass(annotation, BaseModel)


def check_path(path: str) -> tuple[list[Segment], bool]:
    """The path's segments and whether its field is a number; PathError naming the problem."""
    segments = parse_path(path)
    if segments[0][0] in NOT_AXES:
        raise PathError(f"'{segments[0][0]}' is not an axis (only physical and solver fields)")
    model: type[BaseModel] = JobSpec
    where = "the spec"
    for depth, (name, index) in enumerate(segments):
        fields = model.model_fields
        if name not in fields:
            known = ", ".join(sorted(fields))
            raise PathError(f"{where} has no field '{name}' (it has: {known})")
        annotation = _unwrap(fields[name].annotation)
        last = depth == len(segments) - 1
        if typing.get_origin(annotation) is list:
            (item,) = typing.get_args(annotation)
            if index is None:
                raise PathError(f"'{name}' is a list: name an entry, e.g. '{name}[0]'")
            annotation = _unwrap(item)
        elif index is not None:
            raise PathError(f"'{name}' is not a list; '{name}[{index}]' names nothing")
        if _is_model(annotation):
            if last:
                raise PathError(f"'{path}' is a whole object; an axis is one number or text")
            model, where = annotation, f"'{'.'.join(p for p, _ in segments[: depth + 1])}'"
            continue
        if not last:
            raise PathError(f"'{name}' is a value, not an object; '{path}' names nothing")
        if annotation in (float, int):
            return segments, True
        if annotation is str:
            return segments, False
        if typing.get_origin(annotation) is typing.Literal:  # a few allowed values
            choices = typing.get_args(annotation)
            if all(isinstance(c, int | float) and not isinstance(c, bool) for c in choices):
                return segments, True
            if all(isinstance(c, str) for c in choices):
                return segments, False
        raise PathError(f"'{path}' is not a number or text field (a map or list is not an axis)")
    raise PathError(f"'{path}' names nothing")  # unreachable: the loop returns or raises


def prepare_base(spec: dict[str, Any], axis_paths: list[list[Segment]]) -> dict[str, Any]:
    """A copy of the base spec in which every list the axes index exists: ``armor.layers``
    taken from the armour preset when the spec names only the preset."""
    base = copy.deepcopy(spec)
    for segments in axis_paths:
        if segments[0][0] == "armor" and len(segments) > 1 and segments[1][0] == "layers":
            armor = base.setdefault("armor", {})
            if armor.get("layers") is None:
                preset = armor.get("preset", "sic10_uhmwpe12")
                armor["layers"] = presets.load("armors", preset)["spec"]["layers"]
    return base


def check_indices(base: dict[str, Any], path: str, segments: list[Segment]) -> None:
    """PathError when an index of the path lies past the end of the base spec's list."""
    node: Any = base
    for depth, (name, index) in enumerate(segments):
        node = node.get(name) if isinstance(node, dict) else None
        if index is None:
            if node is None:
                return  # an object the spec leaves to its defaults: set_path makes it
            continue
        shown = ".".join(p for p, _ in segments[:depth]) + ("." if depth else "") + name
        if not isinstance(node, list):
            raise PathError(f"the base spec has no list '{shown}' for '{path}' to index")
        if index >= len(node):
            raise PathError(
                f"'{shown}' has {len(node)} entries in the base spec; index {index} is past its end"
            )
        node = node[index]


def set_path(spec: dict[str, Any], segments: list[Segment], value: Any) -> None:
    """Write ``value`` at the path in ``spec`` (in place), making objects the spec leaves out."""
    node: Any = spec
    for depth, (name, index) in enumerate(segments):
        last = depth == len(segments) - 1
        if index is None:
            if last:
                node[name] = value
                return
            if not isinstance(node.get(name), dict):
                node[name] = {}
            node = node[name]
        else:
            if last:
                node[name][index] = value
                return
            node = node[name][index]


def parse_pointer(pointer: str) -> list[str]:
    """An RFC 6901 JSON pointer's reference tokens (``~1`` is ``/``, ``~0`` is ``~``)."""
    if not pointer.startswith("/"):
        raise PathError(
            f"'{pointer}' is not a JSON pointer (it starts with '/', e.g. /bfd/peak_mm)"
        )
    return [t.replace("~1", "/").replace("~0", "~") for t in pointer[1:].split("/")]


def check_pointer(pointer: str) -> list[str]:
    """The pointer's tokens; PathError when it is not a pointer into a result summary."""
    tokens = parse_pointer(pointer)
    if tokens[0] not in SUMMARY_PARTS:
        known = ", ".join(f"/{p}" for p in SUMMARY_PARTS)
        raise PathError(f"'{pointer}' names no part of a result (RESULT.md: {known})")
    return tokens


def read_pointer(document: Any, pointer: str) -> Any:
    """The value at ``pointer`` in ``document``; None when the document has none there."""
    node = document
    for token in parse_pointer(pointer):
        if isinstance(node, dict):
            if token not in node:
                return None
            node = node[token]
        elif isinstance(node, list) and token.isdigit() and int(token) < len(node):
            node = node[int(token)]
        else:
            return None
    return node
