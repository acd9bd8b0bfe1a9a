"""LS-DYNA time histories: ASCII ``nodout`` and ``elout`` blocks (``binout``: ``io_binout``).

A run of another code can be compared like a test. LS-DYNA numbers carry no unit: the mapping's
``"units"`` option (or the ``units`` argument) names the consistent unit system of the run
(``UNIT_SYSTEMS``; default SI ``m-s-kg``). Mapping keys name one history:
``"<id>:<quantity>"`` or ``"<database>:<id>:<quantity>"``, for example ``"1001:z_disp"``
(``nodout``: ``x_disp``..``z_disp``, ``x_vel``.., ``x_accl``.., ``x_coor``..) or
``"55:von_mises"`` (``elout``: ``sig_xx``..``sig_zx``, ``von_mises``, and ``effsg`` or
``plastic_strain`` when printed). Element values are averaged over the integration points of
the element [A: one value per element, as our model's element channels are]. Von Mises stress:
``sqrt(((sxx-syy)^2 + (syy-szz)^2 + (szz-sxx)^2)/2 + 3 (sxy^2 + syz^2 + szx^2))``.
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np

from ..channelset import ChannelSet, make_channel
from ..errors import MeasurementError
from .inputs import (
    Source,
    Target,
    check_limits,
    decode_text,
    expected_unit,
    parse_mapping,
    read_source,
)
from .units import dimension_matches

# name -> (length, time, stress) factors to SI
UNIT_SYSTEMS: dict[str, tuple[float, float, float]] = {
    "m-s-kg": (1.0, 1.0, 1.0),
    "mm-ms-kg": (1e-3, 1e-3, 1e9),  # stress in GPa
    "mm-s-t": (1e-3, 1.0, 1e6),  # stress in MPa
    "mm-ms-g": (1e-3, 1e-3, 1e6),  # stress in MPa
    "cm-us-g": (1e-2, 1e-6, 1e11),  # stress in Mbar
}

_FLOAT = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eEdD][-+]?\d+)?")
_AT_TIME = re.compile(r"\(\s*at\s+time\s*([-+0-9.eEdD]+)\s*\)")
_ELEMENT_LINE = re.compile(r"^\s*(\d+)-\s*(\d+)\s*$")
_STRESS_LINE = re.compile(r"^\s*(\d+)-?\s+([A-Za-z][A-Za-z ]*?)\s+([-+.\d].*)$")
_STRESS = ("sig_xx", "sig_yy", "sig_zz", "sig_xy", "sig_yz", "sig_zx")
_BINOUT_NODOUT = {
    "disp": "displacement",
    "vel": "velocity",
    "accl": "acceleration",
    "coor": "coordinate",
}


def _si_of(quantity: str, system: tuple[float, float, float]) -> tuple[str, float]:
    """SI unit and factor of an LS-DYNA quantity in a unit system."""
    length, time, stress = system
    kind = quantity.rsplit("_", 1)[-1] if "_" in quantity else quantity
    if quantity.startswith("sig_") or quantity in ("von_mises", "effsg"):
        return "Pa", stress
    if quantity == "plastic_strain":
        return "1", 1.0
    return {
        "disp": ("m", length),
        "coor": ("m", length),
        "vel": ("m/s", length / time),
        "accl": ("m/s^2", length / time**2),
    }.get(kind, ("1", 1.0))


def _keyed_targets(
    mapping: dict[str, Any] | None, database: str, label: str, units: str | None
) -> tuple[dict[tuple[int, str], tuple[str, Target]], tuple[float, float, float]]:
    targets, options = parse_mapping(mapping, file=label)
    system_name = units or options.get("units") or "m-s-kg"
    if system_name not in UNIT_SYSTEMS:
        raise MeasurementError(
            f"unit system {system_name!r} is not known ({', '.join(UNIT_SYSTEMS)})",
            file=label,
            field="mapping['units']",
        )
    if not targets:
        raise MeasurementError(
            f'a mapping is needed, for example {{"1001:z_disp": "bfd"}} ({database})',
            file=label,
            field="mapping",
        )
    keyed: dict[tuple[int, str], tuple[str, Target]] = {}
    for key, target in targets.items():
        parts = key.split(":")
        if len(parts) == 3:
            if parts[0] != database:
                raise MeasurementError(
                    f"this file is a {database} file", file=label, field=f"mapping[{key!r}]"
                )
            parts = parts[1:]
        if len(parts) != 2 or not parts[0].strip().isdigit():
            raise MeasurementError(
                "key must be '<id>:<quantity>', e.g. '1001:z_disp'",
                file=label,
                field=f"mapping[{key!r}]",
            )
        keyed[(int(parts[0]), parts[1].strip().lower())] = (key, target)
    return keyed, UNIT_SYSTEMS[system_name]


def _column_name(text: str) -> str:
    return text.strip().lower().replace("-", "_").replace(" ", "_")


def parse_nodout(text: str, label: str) -> dict[float, dict[tuple[int, str], float]]:
    """Time -> {(node id, quantity): value} of an ASCII nodout file."""
    states: dict[float, dict[tuple[int, str], float]] = {}
    current: dict[tuple[int, str], float] | None = None
    names: list[str] | None = None
    for number, line in enumerate(text.splitlines(), start=1):
        if "n o d a l" in line and "p r i n t" in line:
            m = _AT_TIME.search(line)
            if not m:
                raise MeasurementError(
                    "block header without '( at time ... )'", file=label, line=number, field="time"
                )
            t = float(m.group(1).replace("d", "e").replace("D", "e"))
            current = states.setdefault(t, {})
            names = None
            continue
        stripped = line.strip()
        if current is None or not stripped:
            continue
        if stripped.lower().startswith("nodal point"):
            names = [_column_name(c) for c in re.split(r"\s{2,}", stripped)[1:]]
            continue
        if names is None or not stripped[0].isdigit():
            continue
        node_text, _, rest = stripped.partition(" ")
        values = _FLOAT.findall(rest)
        if not node_text.isdigit() or len(values) != len(names):
            raise MeasurementError(
                f"expected a node id and {len(names)} numbers, got {stripped[:60]!r}",
                file=label,
                line=number,
                field="nodal point",
            )
        node = int(node_text)
        for name, value in zip(names, values, strict=True):
            current[(node, name)] = float(value.replace("d", "e").replace("D", "e"))
    if not states:
        raise MeasurementError("no 'n o d a l   p r i n t   o u t' block", file=label)
    return states


def parse_elout(text: str, label: str) -> dict[float, dict[tuple[int, str], float]]:
    """Time -> {(element id, quantity): value averaged over integration points} of an elout."""
    sums: dict[float, dict[tuple[int, str], list[float]]] = {}
    current: dict[tuple[int, str], list[float]] | None = None
    element: int | None = None
    extra: str | None = None
    for number, line in enumerate(text.splitlines(), start=1):
        if "e l e m e n t" in line and "s t r e s s" in line:
            m = _AT_TIME.search(line)
            if not m:
                raise MeasurementError(
                    "block header without '( at time ... )'", file=label, line=number, field="time"
                )
            t = float(m.group(1).replace("d", "e").replace("D", "e"))
            current = sums.setdefault(t, {})
            element = None
            continue
        if current is None or not line.strip():
            continue
        low = line.lower()
        if "plastic" in low:
            extra = "plastic_strain"
        elif "effsg" in low:
            extra = "effsg"
        m = _ELEMENT_LINE.match(line)
        if m:
            element = int(m.group(1))
            continue
        m = _STRESS_LINE.match(line)
        if not m or element is None or "sig-" in low:
            continue
        values = [float(v.replace("d", "e").replace("D", "e")) for v in _FLOAT.findall(m.group(3))]
        if len(values) < 6:
            raise MeasurementError(
                f"expected 6 stress components, got {len(values)}",
                file=label,
                line=number,
                field="sig-xx..sig-zx",
            )
        sxx, syy, szz, sxy, syz, szx = values[:6]
        row = dict(zip(_STRESS, values[:6], strict=True))
        row["von_mises"] = float(
            np.sqrt(
                0.5 * ((sxx - syy) ** 2 + (syy - szz) ** 2 + (szz - sxx) ** 2)
                + 3.0 * (sxy**2 + syz**2 + szx**2)
            )
        )
        if len(values) > 6 and extra:
            row[extra] = values[6]
        for name, value in row.items():
            current.setdefault((element, name), []).append(value)
    if not sums:
        raise MeasurementError("no 'e l e m e n t   s t r e s s' block", file=label)
    return {t: {k: float(np.mean(v)) for k, v in d.items()} for t, d in sums.items()}


def _to_channelset(
    states: dict[float, dict[tuple[int, str], float]], keyed, system, label: str, fmt: str
) -> ChannelSet:
    times = np.array(sorted(states))
    if times.size < 2:
        raise MeasurementError(f"{times.size} time states; at least 2 are needed", file=label)
    groups: dict[str, list[tuple[int, np.ndarray, str]]] = {}
    for (ident, quantity), (key, target) in keyed.items():
        series = np.array([states[t].get((ident, quantity), np.nan) for t in times])
        if not np.any(np.isfinite(series)):
            have = sorted({q for d in states.values() for (i, q) in d if i == ident})
            hint = f"quantities of {ident}: {', '.join(have)}" if have else f"no id {ident}"
            raise MeasurementError(
                f"not in the file ({hint})", file=label, field=f"mapping[{key!r}]"
            )
        si_unit, factor = _si_of(quantity, system)
        expected = expected_unit(target.channel)
        if not dimension_matches(si_unit, expected):
            raise MeasurementError(
                f"{quantity} is in {si_unit}, but '{target.channel}' is in {expected}",
                file=label,
                field=f"mapping[{key!r}]",
            )
        groups.setdefault(target.channel, []).append(
            (target.repeat, series * factor * target.scale, si_unit)
        )
    check_limits(len(groups), {c: len(g) for c, g in groups.items()}, file=label)
    out = ChannelSet(source=label, format=fmt)
    time_s = times * system[1]
    for chan, group in groups.items():
        group.sort(key=lambda g: g[0])
        ks = [g[0] for g in group]
        if len(group) > 1 and (0 in ks or len(set(ks)) != len(ks)):
            raise MeasurementError(
                f"several histories map to '{chan}'; number them '{chan}#1', ...",
                file=label,
                field=f"mapping -> {chan}",
            )
        out.channels[chan] = make_channel(
            chan, group[0][2], time_s, [g[1] for g in group], source=label
        )
    return out


def read_nodout(
    source: Source,
    mapping: dict[str, Any] | None = None,
    *,
    units: str | None = None,
    name: str | None = None,
) -> ChannelSet:
    """Read an ASCII nodout file; ``mapping`` keys ``"<node>:<quantity>"``."""
    data, label = read_source(source, name=name)
    keyed, system = _keyed_targets(mapping, "nodout", label, units)
    return _to_channelset(
        parse_nodout(decode_text(data, label), label), keyed, system, label, "lsdyna-nodout"
    )


def read_elout(
    source: Source,
    mapping: dict[str, Any] | None = None,
    *,
    units: str | None = None,
    name: str | None = None,
) -> ChannelSet:
    """Read an ASCII elout file; ``mapping`` keys ``"<element>:<quantity>"``."""
    data, label = read_source(source, name=name)
    keyed, system = _keyed_targets(mapping, "elout", label, units)
    return _to_channelset(
        parse_elout(decode_text(data, label), label), keyed, system, label, "lsdyna-elout"
    )


__all__ = [
    "UNIT_SYSTEMS",
    "parse_elout",
    "parse_nodout",
    "read_elout",
    "read_nodout",
]
