"""The measurement CSV of FORMATS.md, both ways.

Reading: first column ``time_s`` (increasing), then ``<channel> [<unit>]`` or
``<channel>#<k> [<unit>]`` (repeat k); empty cells are missing samples; ``#`` lines are
comments, of which ``# cfc <channel> <class>`` and
``# sigma <channel> <value in the column's unit>`` are directives.
Units are converted to SI (``units.py``). Every error names the file, line and column.

One reader, ``read_csv_stream``: it parses a binary file line by line into blocks of float64
rows, then into one array per column, so the file's text, its lines and its cells are never in
memory whole. The whole file is UTF-8 (with or without BOM), else ISO-8859-1; of several errors
the file answers with the first in a fixed order: a bad directive line, no header, a bad header,
too few or too many rows, the first bad row, time not increasing, the channels' columns, the
directives' values, a channel without samples. ``read_measurement_csv`` reads bytes, a path or
a file whole (under the size limit) and hands them to it.

Writing: ``write_histories_csv`` is what ``babt run --histories`` and the API's csv format emit.
"""

from __future__ import annotations

import io
import math
import os
import re
from array import array
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import numpy as np

from ...result import Histories
from ..channelset import MAX_SAMPLES, ChannelSet, make_channel
from ..errors import MeasurementError
from .inputs import Source, check_channel_name, check_limits, expected_unit, read_source
from .units import accepted_units, dimension_matches, to_si

_COLUMN = re.compile(r"^(?P<name>[^\[\]#]+?)\s*(?:#(?P<k>[^\s\[]*))?\s*\[(?P<unit>[^\]]*)\]\s*$")
BLOCK_VALUES = 32_768
"""Values parsed as Python floats before they become a float64 block (about 1 MiB of them)."""


def read_measurement_csv(source: Source, *, name: str | None = None) -> ChannelSet:
    """Parse a measurement CSV into a ChannelSet (SI units); a bad file raises MeasurementError."""
    data, label = read_source(source, name=name)
    return read_csv_stream(io.BytesIO(data), name=label)


def read_csv_stream(file: IO[bytes], *, name: str) -> ChannelSet:
    """The measurement CSV in a seekable binary ``file``, parsed line by line (module doc);
    a bad file raises MeasurementError naming ``name``."""
    for encoding in ("utf-8-sig", "iso-8859-1"):
        file.seek(0)
        text = io.TextIOWrapper(file, encoding=encoding, newline=None)
        try:
            scan = _scan(text, name)
        except UnicodeDecodeError:  # not UTF-8 somewhere: the whole file is ISO-8859-1
            continue
        finally:
            text.detach()
        return _channels(scan, name)
    raise AssertionError("ISO-8859-1 decodes every byte")


@dataclass
class _Scan:
    """What one pass over the lines found; each error is the first of its kind."""

    directives: list[tuple[int, str, str, str]] = field(default_factory=list)
    header: list[str] | None = None
    header_line: int = 0
    columns: dict[int, tuple[str, int, float, str, str]] | None = None
    header_error: MeasurementError | None = None
    n_rows: int = 0
    row_error: MeasurementError | None = None
    blocks: list[np.ndarray] = field(default_factory=list)
    row_lines: array[int] = field(default_factory=lambda: array("q"))


def _scan(text: IO[str], label: str) -> _Scan:
    """Every line of ``text`` (to its end, so that a decoding error anywhere is found)."""
    scan = _Scan()
    pending: list[float] = []
    number = 0
    for physical in text:
        for raw in physical.splitlines():  # every line break of str.splitlines
            number += 1
            line = raw.strip()
            if not line:
                continue
            if line.startswith("#"):
                words = line[1:].split()
                if words and words[0].lower() in ("cfc", "sigma"):
                    if len(words) != 3:
                        error = MeasurementError(
                            f"'# {words[0]}' takes a channel and a number, "
                            f"got {' '.join(words[1:])!r}",
                            file=label,
                            line=number,
                            field=words[0].lower(),
                        )
                        for _ in text:  # the encoding is the whole file's: read it to the end
                            pass
                        raise error
                    scan.directives.append((number, words[0].lower(), words[1], words[2]))
                continue
            cells = [c.strip() for c in line.split(",")]
            if scan.header is None:
                scan.header, scan.header_line = cells, number
                try:
                    scan.columns = _parse_header(cells, label, number)
                except MeasurementError as exc:
                    scan.header_error = exc
                continue
            scan.n_rows += 1
            if scan.header_error or scan.row_error or scan.n_rows > MAX_SAMPLES:
                continue  # counted only: an earlier error is what the file answers
            values = _row(cells, scan.header, scan.header_line, number, label)
            if isinstance(values, MeasurementError):
                scan.row_error = values
                continue
            pending += values
            scan.row_lines.append(number)
            if len(pending) >= BLOCK_VALUES:
                scan.blocks.append(np.array(pending, dtype=float).reshape(-1, len(values)))
                pending = []
    if pending:
        scan.blocks.append(np.array(pending, dtype=float).reshape(-1, len(scan.header or ())))
    return scan


def _row(
    cells: list[str], header: list[str], header_line: int, number: int, label: str
) -> list[float] | MeasurementError:
    """One data row's values (NaN for an empty cell), or the error it answers with."""
    n_col = len(header)
    if len(cells) != n_col:
        return MeasurementError(
            f"{len(cells)} cells, but the header (line {header_line}) has {n_col} columns",
            file=label,
            line=number,
        )
    try:
        values = [float(cell) for cell in cells]
    except ValueError:
        pass
    else:
        if all(map(math.isfinite, values)):
            return values
    values = []
    for c, cell in enumerate(cells):
        if cell == "":
            if c == 0:
                return MeasurementError(
                    "time is missing", file=label, line=number, field=f"column 1 ({header[0]})"
                )
            values.append(math.nan)
            continue
        try:
            value = float(cell)
        except ValueError:
            value = math.nan
        if not math.isfinite(value):
            return MeasurementError(
                f"{cell!r} is not a finite number",
                file=label,
                line=number,
                field=f"column {c + 1} ({header[c]})",
            )
        values.append(value)
    return values


def _channels(scan: _Scan, label: str) -> ChannelSet:
    """The ChannelSet of a scanned file, or its first error in the order of the module doc."""
    header, header_line = scan.header, scan.header_line
    if header is None:
        raise MeasurementError(
            "no header line (expected 'time_s,<channel> [<unit>],...')", file=label
        )
    if scan.header_error is not None:
        raise scan.header_error
    assert scan.columns is not None
    columns = scan.columns
    if scan.n_rows < 2:
        raise MeasurementError(f"{scan.n_rows} data rows; at least 2 are needed", file=label)
    if scan.n_rows > MAX_SAMPLES:
        raise MeasurementError(f"{scan.n_rows} rows; the limit is {MAX_SAMPLES}", file=label)
    if scan.row_error is not None:
        raise scan.row_error
    blocks = scan.blocks

    def column(c: int) -> np.ndarray:  # one column at a time: never a copy of the whole table
        return np.concatenate([b[:, c] for b in blocks]) if len(blocks) > 1 else blocks[0][:, c]

    time_s = column(0).copy()
    steps = np.diff(time_s)
    if np.any(steps <= 0):
        r = int(np.argmax(steps <= 0)) + 1
        raise MeasurementError(
            f"time {float(time_s[r])!r} s does not increase (previous {float(time_s[r - 1])!r} s)",
            file=label,
            line=scan.row_lines[r],
            field=f"column 1 ({header[0]})",
        )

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

    cfc, sigma = _directive_values(scan.directives, groups, label)
    out = ChannelSet(source=label, format="csv")
    for chan, group in groups.items():
        group.sort()
        curves = [column(c) * factor for _, c, factor, _, _ in group]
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


def _directive_values(
    directives: list[tuple[int, str, str, str]],
    groups: dict[str, list[tuple[int, int, float, str, str]]],
    label: str,
) -> tuple[dict[str, float], dict[str, float]]:
    """``# cfc`` and ``# sigma`` by channel (sigma in SI, from its first column's unit)."""
    cfc: dict[str, float] = {}
    sigma: dict[str, float] = {}
    for number, kind, chan, text in directives:
        where = f"{kind} {chan}"
        if chan not in groups:
            raise MeasurementError(
                f"'# {kind}' names channel '{chan}', which has no column",
                file=label,
                line=number,
                field=where,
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
                    field=where,
                )
            if chan in cfc:
                raise MeasurementError("second '# cfc' line", file=label, line=number, field=where)
            cfc[chan] = value
        else:
            if not (math.isfinite(value) and value >= 0):
                raise MeasurementError(
                    f"sigma {text!r} must be a number >= 0", file=label, line=number, field=where
                )
            if chan in sigma:
                raise MeasurementError(
                    "second '# sigma' line", file=label, line=number, field=where
                )
            first = sorted(groups[chan])[0]
            sigma[chan] = value * first[2]
    return cfc, sigma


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
