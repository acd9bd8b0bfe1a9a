"""The measurement CSV of FORMATS.md, both ways.

Reading: first column ``time_s`` (increasing), then ``<channel> [<unit>]`` or
``<channel>#<k> [<unit>]`` (repeat k); empty cells are missing samples; ``#`` lines are
comments, of which ``# cfc <channel> <class>`` and
``# sigma <channel> <value in the column's unit>`` are directives.
Units are converted to SI (``units.py``). Every error names the file, line and column.
Writing: ``write_histories_csv`` is what ``babt run --histories`` and the API's csv format emit.
"""

from __future__ import annotations

import io
import math
import os
import re
from pathlib import Path
from typing import IO

import numpy as np

from ...result import Histories
from ..channelset import MAX_SAMPLES, ChannelSet, make_channel
from ..errors import MeasurementError
from .inputs import (
    Source,
    check_channel_name,
    check_limits,
    decode_text,
    expected_unit,
    read_source,
)
from .units import accepted_units, dimension_matches, to_si

_COLUMN = re.compile(r"^(?P<name>[^\[\]#]+?)\s*(?:#(?P<k>[^\s\[]*))?\s*\[(?P<unit>[^\]]*)\]\s*$")


def read_measurement_csv(source: Source, *, name: str | None = None) -> ChannelSet:
    """Parse a measurement CSV into a ChannelSet (SI units); a bad file raises MeasurementError."""
    data, label = read_source(source, name=name)
    lines = decode_text(data, label).splitlines()
    directives: list[tuple[int, str, str, str]] = []  # (line, kind, channel, value)
    header: list[str] | None = None
    header_line = 0
    rows: list[tuple[int, list[str]]] = []
    for number, raw in enumerate(lines, start=1):
        line = raw.strip()
        if not line:
            continue
        if line.startswith("#"):
            words = line[1:].split()
            if words and words[0].lower() in ("cfc", "sigma"):
                if len(words) != 3:
                    raise MeasurementError(
                        f"'# {words[0]}' takes a channel and a number, got {' '.join(words[1:])!r}",
                        file=label,
                        line=number,
                        field=words[0].lower(),
                    )
                directives.append((number, words[0].lower(), words[1], words[2]))
            continue
        cells = [c.strip() for c in line.split(",")]
        if header is None:
            header, header_line = cells, number
        else:
            rows.append((number, cells))
    if header is None:
        raise MeasurementError(
            "no header line (expected 'time_s,<channel> [<unit>],...')", file=label
        )
    columns = _parse_header(header, label, header_line)
    if len(rows) < 2:
        raise MeasurementError(f"{len(rows)} data rows; at least 2 are needed", file=label)
    if len(rows) > MAX_SAMPLES:
        raise MeasurementError(f"{len(rows)} rows; the limit is {MAX_SAMPLES}", file=label)

    n_col = len(header)
    table = np.full((len(rows), n_col), np.nan)
    for r, (number, cells) in enumerate(rows):
        if len(cells) != n_col:
            raise MeasurementError(
                f"{len(cells)} cells, but the header (line {header_line}) has {n_col} columns",
                file=label,
                line=number,
            )
        for c, cell in enumerate(cells):
            if cell == "":
                if c == 0:
                    raise MeasurementError(
                        "time is missing", file=label, line=number, field=f"column 1 ({header[0]})"
                    )
                continue
            try:
                value = float(cell)
            except ValueError:
                value = math.nan
                bad = True
            else:
                bad = not math.isfinite(value)
            if bad:
                raise MeasurementError(
                    f"{cell!r} is not a finite number",
                    file=label,
                    line=number,
                    field=f"column {c + 1} ({header[c]})",
                )
            table[r, c] = value
    time_s = table[:, 0]
    steps = np.diff(time_s)
    if np.any(steps <= 0):
        r = int(np.argmax(steps <= 0)) + 1
        raise MeasurementError(
            f"time {time_s[r]!r} s does not increase (previous {time_s[r - 1]!r} s)",
            file=label,
            line=rows[r][0],
            field=f"column 1 ({header[0]})",
        )

    # group columns by channel
    groups: dict[str, list[tuple[int, int, float, str, str]]] = {}
    for c, (chan, k, factor, si_unit, unit) in columns.items():
        groups.setdefault(chan, []).append((k, c, factor, si_unit, unit))
    check_limits(len(groups), {ch: len(g) for ch, g in groups.items()}, file=label)
    for chan, group in groups.items():
        plain = [g for g in group if g[0] == 0]
        if plain and len(group) > 1:
            raise MeasurementError(
                f"channel '{chan}' has a plain column and repeat columns; use '{chan}#1', ...",
                file=label,
                line=header_line,
                field=header[plain[0][1]],
            )
        ks = [g[0] for g in group]
        if len(set(ks)) != len(ks):
            raise MeasurementError(
                f"repeat numbers of '{chan}' appear twice", file=label, line=header_line, field=chan
            )

    cfc: dict[str, float] = {}
    sigma: dict[str, float] = {}
    for number, kind, chan, text in directives:
        field = f"{kind} {chan}"
        if chan not in groups:
            raise MeasurementError(
                f"'# {kind}' names channel '{chan}', which has no column",
                file=label,
                line=number,
                field=field,
            )
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if kind == "cfc":
            if not (math.isfinite(value) and value > 0):
                raise MeasurementError(
                    f"CFC class {text!r} must be a positive number",
                    file=label,
                    line=number,
                    field=field,
                )
            if chan in cfc:
                raise MeasurementError("second '# cfc' line", file=label, line=number, field=field)
            cfc[chan] = value
        else:
            if not (math.isfinite(value) and value >= 0):
                raise MeasurementError(
                    f"sigma {text!r} must be a number >= 0", file=label, line=number, field=field
                )
            if chan in sigma:
                raise MeasurementError(
                    "second '# sigma' line", file=label, line=number, field=field
                )
            first = sorted(groups[chan])[0]
            sigma[chan] = value * first[2]  # in the unit of the channel's first column

    out = ChannelSet(source=label, format="csv")
    for chan, group in groups.items():
        group.sort()
        curves = [table[:, c] * factor for _, c, factor, _, _ in group]
        if not any(np.any(np.isfinite(cv)) for cv in curves):
            raise MeasurementError(
                f"channel '{chan}' has no samples", file=label, field=header[group[0][1]]
            )
        out.channels[chan] = make_channel(
            chan,
            group[0][3],
            time_s,
            curves,
            cfc=cfc.get(chan),
            sigma=sigma.get(chan),
            source=label,
        )
    return out


def _parse_header(
    header: list[str], label: str, line: int
) -> dict[int, tuple[str, int, float, str, str]]:
    """Column index -> (channel, repeat, factor to SI, SI unit, unit as written)."""
    if header[0] != "time_s":
        raise MeasurementError(
            f"first column must be 'time_s', got {header[0]!r}",
            file=label,
            line=line,
            field="column 1",
        )
    if len(header) < 2:
        raise MeasurementError("no channel columns", file=label, line=line)
    columns: dict[int, tuple[str, int, float, str, str]] = {}
    seen: dict[tuple[str, int], int] = {}
    for c, text in enumerate(header[1:], start=1):
        field = f"column {c + 1} ({text})"
        m = _COLUMN.match(text)
        if not m:
            raise MeasurementError(
                "expected '<channel> [<unit>]' or '<channel>#<k> [<unit>]'",
                file=label,
                line=line,
                field=field,
            )
        chan, k_text, unit = m.group("name").strip(), m.group("k"), m.group("unit").strip()
        try:
            check_channel_name(chan)
        except ValueError as exc:
            raise MeasurementError(str(exc), file=label, line=line, field=field) from exc
        k = 0
        if k_text is not None:
            if not k_text.isdigit() or int(k_text) < 1:
                raise MeasurementError(
                    f"repeat number '#{k_text}' must be a positive integer",
                    file=label,
                    line=line,
                    field=field,
                )
            k = int(k_text)
        try:
            si_unit, factor = to_si(unit)
        except KeyError:
            raise MeasurementError(
                f"unit {unit!r} is not accepted (accepted: {', '.join(accepted_units())})",
                file=label,
                line=line,
                field=field,
            ) from None
        expected = expected_unit(chan)
        if not dimension_matches(si_unit, expected):
            raise MeasurementError(
                f"unit {unit!r} converts to {si_unit}, but channel '{chan}' is in {expected}",
                file=label,
                line=line,
                field=field,
            )
        if (chan, k) in seen:
            raise MeasurementError(
                f"column repeats column {seen[(chan, k)] + 1}", file=label, line=line, field=field
            )
        seen[(chan, k)] = c
        columns[c] = (chan, k, factor, si_unit, unit)
    return columns


def histories_csv_text(histories: Histories, *, channels: list[str] | None = None) -> str:
    """The measurement CSV of ``histories`` (SI units, 9 significant digits after the point)."""
    h = histories.select(channels)
    names = list(h.channels)
    buf = io.StringIO()
    buf.write(",".join(["time_s"] + [f"{n} [{h.units[n]}]" for n in names]) + "\n")
    if h.n:
        table = np.column_stack([h.t_s] + [np.asarray(h.channels[n], dtype=float) for n in names])
        if np.all(np.isfinite(table)):
            np.savetxt(buf, table, fmt="%.9e", delimiter=",")
        else:  # a missing sample is an empty cell (FORMATS.md)
            for row in table:
                buf.write(",".join(f"{v:.9e}" if math.isfinite(v) else "" for v in row) + "\n")
    return buf.getvalue()


def write_histories_csv(
    histories: Histories,
    path_or_file: str | os.PathLike | IO[str],
    *,
    channels: list[str] | None = None,
) -> None:
    """Write ``histories`` as the measurement CSV to a path or an open text file."""
    text = histories_csv_text(histories, channels=channels)
    if isinstance(path_or_file, str | os.PathLike):
        Path(path_or_file).write_text(text, encoding="utf-8")
    else:
        path_or_file.write(text)
