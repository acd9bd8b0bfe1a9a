"""An uploaded measurement file read from its spooled copy, never held whole in memory as text.

Starlette spools a multipart file part to a temporary file once it passes 1 MiB. Its size and
SHA-256 are read from there in chunks, and a CSV is parsed from there line by line into blocks
of float64 rows, then into one array per column: the file's bytes, its text, its lines and its
cells are never in memory whole. The rules, the messages and their order are those of
``solver.validation.io.io_csv.read_measurement_csv`` (UTF-8 for the whole file, else
ISO-8859-1; the first error in the order that reader finds them); ``tests/service/
test_service_limits.py`` holds the two to the same answers. The other formats' readers take
bytes, so those files (ISO-MME zips, LS-DYNA output) are read whole.
"""

from __future__ import annotations

import hashlib
import io
import math
from array import array
from dataclasses import dataclass, field
from typing import IO, Any

import numpy as np

from solver.validation import MeasurementError, read_measurement
from solver.validation.channelset import MAX_SAMPLES, ChannelSet, make_channel
from solver.validation.io.inputs import check_limits
from solver.validation.io.io_csv import _parse_header
from solver.validation.io.readers import _rename, detect_format

CHUNK_BYTES = 1 << 20
BLOCK_VALUES = 32_768
"""Values parsed as Python floats before they become a float64 block (about 1 MiB of them)."""
DETECT_BYTES = 1_000_000
"""What ``detect_format`` reads of a file (its first 4 kB and 1 MB)."""


def size_and_sha256(file: IO[bytes]) -> tuple[int, str]:
    """The file's size in bytes and SHA-256, read in chunks from the start."""
    file.seek(0)
    digest = hashlib.sha256()
    size = 0
    while chunk := file.read(CHUNK_BYTES):
        digest.update(chunk)
        size += len(chunk)
    return size, digest.hexdigest()


def read_measurement_file(
    file: IO[bytes], *, mapping: dict[str, Any] | None, format: str | None, name: str
) -> ChannelSet:
    """``solver.validation.read_measurement`` of an uploaded file, a CSV streamed."""
    file.seek(0)
    fmt = format or detect_format(file.read(DETECT_BYTES))
    if fmt != "csv":
        file.seek(0)
        return read_measurement(file.read(), mapping=mapping, format=fmt, name=name)
    channels = read_csv(file, label=name)
    return _rename(channels, mapping, name) if mapping else channels


def read_csv(file: IO[bytes], *, label: str) -> ChannelSet:
    """The measurement CSV of FORMATS.md in ``file``; a bad file raises MeasurementError."""
    for encoding in ("utf-8-sig", "iso-8859-1"):
        file.seek(0)
        text = io.TextIOWrapper(file, encoding=encoding, newline=None)
        try:
            scan = _scan(text, label)
        except UnicodeDecodeError:  # not UTF-8 somewhere: the whole file is ISO-8859-1
            continue
        finally:
            text.detach()
        return _channels(scan, label)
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
        for raw in physical.splitlines():  # the line breaks of str.splitlines, as the reader's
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
                        for _ in text:  # the reader raises this before anything else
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
    """One data row's values (NaN for an empty cell), or the error the reader gives for it."""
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
    """The ChannelSet of a scanned file, or its first error in the reader's order."""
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
            f"time {time_s[r]!r} s does not increase (previous {time_s[r - 1]!r} s)",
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
