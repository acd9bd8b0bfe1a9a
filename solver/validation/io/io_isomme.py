"""ISO/TS 13499 (ISO-MME) test folders and zips.

Layout read: ``<test>.mme`` (test header) at the test's root, ``Channel/<test>.chn`` (channel list,
optional) and ``Channel/<test>.001``, ``.002``, ... one channel each: header lines
``key :value`` (``Channel code``, ``Name of the channel``, ``Unit``, ``Time of first sample`` [s],
``Sampling interval`` [s], ``Number of samples``, ``Channel frequency class``) followed by one
value per line. Channel codes (or channel names) are mapped to our channel names by the mapping
given with the upload (``inputs.parse_mapping``); unmapped channels are skipped. Units are
converted to SI; a numeric ``Channel frequency class`` becomes the channel's CFC class.
"""

from __future__ import annotations

import io
import math
import os
import re
import zipfile
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Any

import numpy as np

from ...channels import CHANNEL_UNITS
from ..channelset import MAX_SAMPLES, MAX_UPLOAD_BYTES, ChannelSet, make_channel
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
from .units import dimension_matches, to_si

_CHANNEL_FILE = re.compile(r"\.(\d{3,})$")
NOVALUE = "novalue"


@dataclass
class _ChannelFile:
    path: str
    label: str
    header: dict[str, tuple[int, str]]  # lower-case key -> (line, value)
    data_start: int  # 0-based index of the first data line
    lines: list[str]

    def get(self, key: str) -> tuple[int, str] | None:
        item = self.header.get(key.lower())
        if item is None or item[1].strip().lower() == NOVALUE or not item[1].strip():
            return None
        return item


def read_isomme(
    source: Source, mapping: dict[str, Any] | None = None, *, name: str | None = None
) -> ChannelSet:
    """Read an ISO-MME folder (a path) or zip (path, bytes or file) into a ChannelSet."""
    files, label = _load_tree(source, name)
    targets, _ = parse_mapping(mapping, file=label)
    mme = [p for p in files if p.lower().endswith(".mme")]
    if not mme:
        raise MeasurementError("no ISO-MME header file '<test>.mme' found", file=label)
    if len(mme) > 1:
        raise MeasurementError(
            f"{len(mme)} .mme files ({', '.join(sorted(mme))}); one per test", file=label
        )
    root = PurePosixPath(mme[0]).parent
    channel_dir = [
        p
        for p in files
        if PurePosixPath(p).parent.parent == root
        and PurePosixPath(p).parent.name.lower() == "channel"
    ]
    chan_files = sorted(p for p in channel_dir if _CHANNEL_FILE.search(p))
    if not chan_files:
        raise MeasurementError("no channel files 'Channel/<test>.001' ...", file=label)
    names_from_chn = _read_chn(files, channel_dir, label, chan_files)

    parsed: list[tuple[_ChannelFile, str, str]] = []  # (file, code, channel name)
    for path in chan_files:
        cf = _parse_header(files[path], path, f"{label}:{path}" if label != path else path)
        code_item = cf.get("Channel code")
        number = _channel_number(path)
        listed_code, listed_name = names_from_chn.get(number, ("", ""))
        code = code_item[1].strip() if code_item else listed_code
        name_item = cf.get("Name of the channel")
        ch_name = name_item[1].strip() if name_item else listed_name
        if not code and not ch_name:
            raise MeasurementError(
                "no 'Channel code' or 'Name of the channel'", file=cf.label, field="Channel code"
            )
        parsed.append((cf, code, ch_name))

    chosen: list[tuple[_ChannelFile, str, Target]] = []
    used_keys: set[str] = set()
    for cf, code, ch_name in parsed:
        if targets:
            key = code if code in targets else ch_name if ch_name in targets else None
            if key is None:
                continue
            used_keys.add(key)
            chosen.append((cf, key, targets[key]))
        elif code in CHANNEL_UNITS:  # no mapping: codes that are already our names
            chosen.append((cf, code, Target(code)))
    unknown = [k for k in targets if k not in used_keys]
    if unknown:
        available = ", ".join(c for _, c, _ in parsed)
        raise MeasurementError(
            f"no channel with code or name {unknown[0]!r} (the file has: {available})",
            file=label,
            field=f"mapping[{unknown[0]!r}]",
        )
    if not chosen:
        available = ", ".join(c for _, c, _ in parsed)
        raise MeasurementError(
            f"no channel is mapped to ours; give a mapping from these codes: {available}",
            file=label,
            field="mapping",
        )

    groups: dict[str, list[tuple[int, np.ndarray, np.ndarray, float | None, str, str]]] = {}
    for cf, key, target in chosen:
        t, v, si_unit, cfc = _read_channel(cf)
        expected = expected_unit(target.channel)
        if not dimension_matches(si_unit, expected):
            line, unit = cf.header["unit"]
            raise MeasurementError(
                f"unit {unit.strip()!r} converts to {si_unit}, but '{key}' is mapped to "
                f"'{target.channel}', which is in {expected}",
                file=cf.label,
                line=line,
                field="Unit",
            )
        groups.setdefault(target.channel, []).append(
            (target.repeat, t, v * target.scale, cfc, si_unit, cf.label)
        )
    check_limits(len(groups), {c: len(g) for c, g in groups.items()}, file=label)

    out = ChannelSet(source=label, format="iso-mme")
    for chan, group in groups.items():
        group.sort(key=lambda g: g[0])
        ks = [g[0] for g in group]
        if len(group) > 1 and (0 in ks or len(set(ks)) != len(ks)):
            raise MeasurementError(
                f"several channels map to '{chan}'; number them as repeats '{chan}#1', '{chan}#2'",
                file=label,
                field=f"mapping -> {chan}",
            )
        t0 = group[0][1]
        curves = [group[0][2]]
        for _, t, v, _, _, _ in group[1:]:
            same = t.size == t0.size and np.allclose(t, t0, rtol=0, atol=1e-12)
            curves.append(v if same else np.interp(t0, t, v, left=np.nan, right=np.nan))
        cfcs = {g[3] for g in group}
        if len(cfcs) > 1:
            raise MeasurementError(
                f"repeats of '{chan}' have different CFC classes {sorted(map(str, cfcs))}",
                file=label,
                field="Channel frequency class",
            )
        out.channels[chan] = make_channel(
            chan,
            group[0][4],
            t0,
            curves,
            cfc=group[0][3],
            source=", ".join(g[5] for g in group),
        )
    return out


def _channel_number(path: str) -> str:
    """``"Channel/T1.003"`` -> ``"003"`` (callers pass only paths that match)."""
    m = _CHANNEL_FILE.search(path)
    return m.group(1) if m else ""


def _load_tree(source: Source, name: str | None) -> tuple[dict[str, bytes], str]:
    """Relative POSIX path -> bytes of every file of a folder or zip, under the size limit."""
    if isinstance(source, str | os.PathLike) and Path(source).is_dir():
        base = Path(source)
        label = name or base.name
        files: dict[str, bytes] = {}
        total = 0
        for path in sorted(base.rglob("*")):
            if path.is_file():
                total += path.stat().st_size
                if total > MAX_UPLOAD_BYTES:
                    raise MeasurementError(
                        f"folder holds more than {MAX_UPLOAD_BYTES // 2**20} MiB", file=label
                    )
                files[path.relative_to(base).as_posix()] = path.read_bytes()
        return files, label
    data, label = read_source(source, name=name)
    try:
        archive = zipfile.ZipFile(io.BytesIO(data))
    except zipfile.BadZipFile:
        raise MeasurementError(
            "not a zip archive (an ISO-MME upload is a zip)", file=label
        ) from None
    files = {}
    with archive:
        infos = [i for i in archive.infolist() if not i.is_dir()]
        total = sum(i.file_size for i in infos)
        if total > MAX_UPLOAD_BYTES:
            raise MeasurementError(
                f"archive unpacks to {total / 2**20:.1f} MiB; the limit is "
                f"{MAX_UPLOAD_BYTES // 2**20} MiB",
                file=label,
            )
        for info in infos:
            files[info.filename.replace("\\", "/")] = archive.read(info)
    return files, label


def _read_chn(
    files: dict[str, bytes], channel_dir: list[str], label: str, chan_files: list[str]
) -> dict[str, tuple[str, str]]:
    """Channel number -> (code, name) from the ``.chn`` list; listed files must exist."""
    chn = [p for p in channel_dir if p.lower().endswith(".chn")]
    if not chn:
        return {}
    path = chn[0]
    where = f"{label}:{path}"
    numbers = {_channel_number(p) for p in chan_files}
    out: dict[str, tuple[str, str]] = {}
    declared = None
    for i, line in enumerate(decode_text(files[path], where).splitlines(), start=1):
        key, sep, value = line.partition(":")
        if not sep:
            continue
        key_l = key.strip().lower()
        if key_l == "number of channels":
            try:
                declared = (int(value.strip()), i)
            except ValueError:
                raise MeasurementError(
                    f"{value.strip()!r} is not a whole number",
                    file=where,
                    line=i,
                    field=key.strip(),
                ) from None
        m = re.match(r"name of channel\s+(\d+)", key_l)
        if m:
            number = m.group(1).zfill(3)
            if number not in numbers:
                raise MeasurementError(
                    f"channel {number} is listed but its file is missing",
                    file=where,
                    line=i,
                    field=key.strip(),
                )
            code, _, text = value.partition("/")
            out[number] = (code.strip(), text.strip())
    if declared and declared[0] != len(chan_files):
        raise MeasurementError(
            f"says {declared[0]} channels, the folder has {len(chan_files)} channel files",
            file=where,
            line=declared[1],
            field="Number of channels",
        )
    return out


def _parse_header(data: bytes, path: str, label: str) -> _ChannelFile:
    lines = decode_text(data, label).splitlines()
    header: dict[str, tuple[int, str]] = {}
    start = len(lines)
    for i, line in enumerate(lines):
        key, sep, value = line.partition(":")
        if not sep:
            if not line.strip():
                continue
            start = i
            break
        header[key.strip().lower()] = (i + 1, value)
    return _ChannelFile(path, label, header, start, lines)


def _number(cf: _ChannelFile, key: str, *, positive: bool = False) -> float:
    item = cf.get(key)
    if item is None:
        raise MeasurementError("missing (or NOVALUE)", file=cf.label, field=key)
    line, text = item
    try:
        value = float(text.strip().replace(",", "."))
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or (positive and value <= 0):
        need = "a positive number" if positive else "a number"
        raise MeasurementError(
            f"{text.strip()!r} is not {need}", file=cf.label, line=line, field=key
        )
    return value


def _read_channel(cf: _ChannelFile) -> tuple[np.ndarray, np.ndarray, str, float | None]:
    """Time [s], values [SI], SI unit and CFC class of one channel file."""
    t0 = _number(cf, "Time of first sample")
    dt = _number(cf, "Sampling interval", positive=True)
    unit_item = cf.get("Unit")
    if unit_item is None:
        raise MeasurementError("missing (or NOVALUE)", file=cf.label, field="Unit")
    try:
        si_unit, factor = to_si(unit_item[1])
    except KeyError:
        raise MeasurementError(
            f"unit {unit_item[1].strip()!r} is not known",
            file=cf.label,
            line=unit_item[0],
            field="Unit",
        ) from None
    cfc = None
    cfc_item = cf.get("Channel frequency class")
    if cfc_item is not None:
        cfc = _number(cf, "Channel frequency class", positive=True)
    values = []
    for i in range(cf.data_start, len(cf.lines)):
        text = cf.lines[i].strip()
        if not text:
            continue
        try:
            v = float(text)
        except ValueError:
            v = math.nan
        if not math.isfinite(v):
            raise MeasurementError(
                f"{text!r} is not a finite number", file=cf.label, line=i + 1, field="data"
            )
        values.append(v)
    if len(values) < 2:
        raise MeasurementError(
            f"{len(values)} samples; at least 2 are needed", file=cf.label, field="data"
        )
    if len(values) > MAX_SAMPLES:
        raise MeasurementError(
            f"{len(values)} samples; the limit is {MAX_SAMPLES}", file=cf.label, field="data"
        )
    n_item = cf.get("Number of samples")
    if n_item is not None:
        n_declared = _number(cf, "Number of samples")
        if int(n_declared) != len(values):
            raise MeasurementError(
                f"says {int(n_declared)} samples, the file has {len(values)}",
                file=cf.label,
                line=n_item[0],
                field="Number of samples",
            )
    t = t0 + dt * np.arange(len(values))
    return t, np.asarray(values) * factor, si_unit, cfc
