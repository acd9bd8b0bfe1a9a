"""LS-DYNA binout (LSDA) histories through ``lasso.dyna.Binout`` (lasso-python).

Read: ``nodout`` (``x_displacement`` ..., for mapping quantities ``x_disp`` ...) and solid
``elout`` (``sig_xx`` ... and von Mises from them). Mapping keys ``"nodout:<id>:<quantity>"`` or
``"elout:<id>:<quantity>"``; units as for the ASCII files (``io_lsdyna.UNIT_SYSTEMS``).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from ..channelset import ChannelSet
from ..errors import MeasurementError
from .inputs import Source, check_limits, parse_mapping, read_source
from .io_lsdyna import _BINOUT_NODOUT, _STRESS, _keyed_targets, _to_channelset


def read_binout(
    source: Source,
    mapping: dict[str, Any] | None = None,
    *,
    units: str | None = None,
    name: str | None = None,
) -> ChannelSet:
    """Read nodout and solid elout histories of a binout through ``lasso.dyna.Binout``.

    Mapping keys: ``"nodout:<node>:<quantity>"`` or ``"elout:<element>:<quantity>"``.
    """
    if isinstance(source, str | os.PathLike):
        label = name or Path(source).name
        read_source(source, name=name)  # size limit and existence
        return _read_binout_path(str(source), mapping, units, label)
    data, label = read_source(source, name=name)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "binout"
        path.write_bytes(data)
        return _read_binout_path(str(path), mapping, units, label)


def _check_lsda_header(head: bytes, label: str) -> None:
    """LSDA files open with 8 bytes: header length, then sizes of length, offset, command and
    type fields (1, 2, 4 or 8) and a byte-order flag (0 or 1); anything else is not a binout."""
    sizes = {1, 2, 4, 8}
    if len(head) < 8 or head[0] < 8 or not set(head[1:5]) <= sizes or head[5] not in (0, 1):
        raise MeasurementError("not a readable binout (no LSDA header)", file=label)


def _read_binout_path(path: str, mapping, units, label: str) -> ChannelSet:
    from lasso.dyna import Binout

    with open(path, "rb") as fh:
        _check_lsda_header(fh.read(8), label)

    targets, options = parse_mapping(mapping, file=label)
    by_db: dict[str, dict[str, Any]] = {}
    for key, value in (mapping or {}).items():
        if key in targets:
            db = key.split(":")[0] if key.count(":") == 2 else ""
            if db not in ("nodout", "elout"):
                raise MeasurementError(
                    "binout keys are 'nodout:<id>:<qty>' or 'elout:<id>:<qty>'",
                    file=label,
                    field=f"mapping[{key!r}]",
                )
            by_db.setdefault(db, {"units": units or options.get("units")})[key] = value
    if not by_db:
        raise MeasurementError(
            'a mapping is needed, e.g. {"nodout:1001:z_disp": "bfd"}', file=label, field="mapping"
        )
    try:
        binout = Binout(path)
        tops = binout.read()
    except Exception as exc:  # lasso raises assorted errors on files that are not LSDA
        raise MeasurementError(
            f"not a readable binout ({type(exc).__name__}: {exc})", file=label
        ) from None
    out = ChannelSet(source=label, format="lsdyna-binout")
    for db, db_mapping in by_db.items():
        if db not in tops:
            raise MeasurementError(
                f"the binout has no {db} (it has {', '.join(tops)})", file=label, field=db
            )
        keyed, system = _keyed_targets(
            {k: v for k, v in db_mapping.items() if v is not None}, db, label, db_mapping["units"]
        )
        states = _binout_states(binout, db, keyed, label)
        part = _to_channelset(states, keyed, system, label, "lsdyna-binout")
        for chan in part:
            if chan in out:
                raise MeasurementError(f"'{chan}' is mapped twice", file=label, field=chan)
            out.channels[chan] = part[chan]
    check_limits(len(out), {}, file=label)
    return out


def _binout_states(binout, db: str, keyed, label: str) -> dict[float, dict[tuple[int, str], float]]:
    path = (db,) if db == "nodout" else (db, "solid")
    try:
        ids = np.atleast_1d(np.asarray(binout.read(*path, "ids"))).astype(int).ravel()
        time = np.atleast_1d(np.asarray(binout.read(*path, "time"), dtype=float))
    except Exception as exc:
        raise MeasurementError(
            f"cannot read {'/'.join(path)} ids and time ({exc})", file=label, field=db
        ) from None
    wanted = {q for (_, q) in keyed}
    columns: dict[str, np.ndarray] = {}
    needed = set(_STRESS) if "von_mises" in wanted else set()
    for quantity in wanted | needed:
        if quantity == "von_mises":
            continue
        if db == "nodout":
            axis, _, kind = quantity.partition("_")
            var = f"{axis}_{_BINOUT_NODOUT.get(kind, kind)}"
        else:
            var = quantity
        try:
            arr = np.asarray(binout.read(*path, var), dtype=float)
        except Exception:
            arr = np.empty(0)
        if arr.size == 0:
            raise MeasurementError(
                f"the binout has no {'/'.join(path)}/{var}", file=label, field=quantity
            )
        arr = arr.reshape(time.size, -1)
        if arr.shape[1] != ids.size:  # several integration points per element: average
            arr = arr.reshape(time.size, ids.size, -1).mean(axis=2)
        columns[quantity] = arr
    if "von_mises" in wanted:
        sxx, syy, szz, sxy, syz, szx = (columns[q] for q in _STRESS)
        columns["von_mises"] = np.sqrt(
            0.5 * ((sxx - syy) ** 2 + (syy - szz) ** 2 + (szz - sxx) ** 2)
            + 3.0 * (sxy**2 + syz**2 + szx**2)
        )
    index = {int(i): k for k, i in enumerate(ids)}
    states: dict[float, dict[tuple[int, str], float]] = {}
    for r, t in enumerate(time):
        row = states.setdefault(float(t), {})
        for ident, quantity in keyed:
            if ident in index:
                row[(ident, quantity)] = float(columns[quantity][r, index[ident]])
    return states
