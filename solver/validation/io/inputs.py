"""Reading an upload (path, bytes or file object) under the size limit, and the channel mapping.

Mapping (API.md ``mapping``): a JSON object from the file's channel names or codes to ours.
A value is our channel name, optionally with ``#k`` for repeat k (``"bfd#2"``), or an object
``{"channel": "bfd", "scale": -1.0}`` when the file's axis points the other way (the scale
multiplies the SI values). The key ``"units"`` is reserved for LS-DYNA files, whose numbers carry
no units: it names the consistent unit system (see ``io_lsdyna.UNIT_SYSTEMS``).
"""

from __future__ import annotations

import io
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from ...channels import unit_of
from ..channelset import MAX_CHANNELS, MAX_REPEATS, MAX_UPLOAD_BYTES
from ..errors import MeasurementError

Source = str | os.PathLike | bytes | bytearray | IO[bytes] | IO[str]
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_.]*$")
RESERVED_KEYS = frozenset({"units"})


def read_source(source: Source, *, name: str | None = None) -> tuple[bytes, str]:
    """The bytes of an upload and a display name; more than 50 MiB raises MeasurementError."""
    if isinstance(source, bytes | bytearray):
        data, label = bytes(source), name or "<upload>"
    elif isinstance(source, str | os.PathLike):
        path = Path(source)
        label = name or path.name
        try:
            size = path.stat().st_size
        except OSError as exc:
            raise MeasurementError(f"cannot read: {exc.strerror}", file=label) from exc
        _check_size(size, label)
        data = path.read_bytes()
    else:
        label = name or getattr(source, "name", None) or "<upload>"
        label = Path(str(label)).name
        raw = source.read(MAX_UPLOAD_BYTES + 1)
        data = raw.encode() if isinstance(raw, str) else bytes(raw)
    _check_size(len(data), label)
    return data, label


def _check_size(size: int, label: str) -> None:
    if size > MAX_UPLOAD_BYTES:
        raise MeasurementError(
            f"file is {size / 2**20:.1f} MiB; the limit is {MAX_UPLOAD_BYTES // 2**20} MiB",
            file=label,
        )


def decode_text(data: bytes, label: str) -> str:
    """Text of a file: UTF-8 (with or without BOM), else ISO-8859-1 as ISO-MME files often are."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        return data.decode("iso-8859-1")


def text_stream(data: bytes, label: str) -> io.StringIO:
    return io.StringIO(decode_text(data, label))


@dataclass(frozen=True)
class Target:
    """Where a file's channel goes: our channel name, repeat number (0 = single) and a scale."""

    channel: str
    repeat: int = 0
    scale: float = 1.0


def split_repeat(name: str) -> tuple[str, int]:
    """``"bfd#2"`` -> ``("bfd", 2)``; ``"bfd"`` -> ``("bfd", 0)``; bad suffix: ValueError."""
    if "#" not in name:
        return name, 0
    base, _, k = name.partition("#")
    if not k.isdigit() or int(k) < 1:
        raise ValueError(f"repeat suffix '#{k}' must be a positive integer")
    return base, int(k)


def check_channel_name(name: str) -> None:
    if not _NAME.match(name):
        raise ValueError(f"'{name}' is not a channel name (letters, digits, '_' and '.')")


def parse_mapping(mapping: dict[str, Any] | None, *, file: str) -> tuple[dict[str, Target], dict]:
    """Targets by file key, and options (``units``); bad entries raise MeasurementError."""
    if mapping is None:
        return {}, {}
    if not isinstance(mapping, dict):
        raise MeasurementError("mapping must be a JSON object", file=file, field="mapping")
    targets: dict[str, Target] = {}
    options: dict[str, Any] = {}
    for key, value in mapping.items():
        if key in RESERVED_KEYS:
            options[key] = value
            continue
        field = f"mapping[{key!r}]"
        scale = 1.0
        if isinstance(value, dict):
            name = value.get("channel")
            scale = value.get("scale", 1.0)
            if not isinstance(scale, int | float) or isinstance(scale, bool) or scale == 0:
                raise MeasurementError("scale must be a non-zero number", file=file, field=field)
        else:
            name = value
        if not isinstance(name, str):
            raise MeasurementError(
                "value must be a channel name or {'channel', 'scale'}", file=file, field=field
            )
        try:
            base, k = split_repeat(name)
            check_channel_name(base)
        except ValueError as exc:
            raise MeasurementError(str(exc), file=file, field=field) from exc
        targets[str(key)] = Target(base, k, float(scale))
    return targets, options


def check_limits(n_channels: int, n_repeats: dict[str, int], *, file: str) -> None:
    if n_channels > MAX_CHANNELS:
        raise MeasurementError(
            f"{n_channels} channels; the limit is {MAX_CHANNELS} per measurement", file=file
        )
    for name, n in n_repeats.items():
        if n > MAX_REPEATS:
            raise MeasurementError(
                f"{n} repeats of '{name}'; the limit is {MAX_REPEATS}", file=file, field=name
            )


def expected_unit(channel: str) -> str:
    return unit_of(channel)
