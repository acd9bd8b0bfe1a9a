"""The diagnosis of a shot sequence: every shot's channels as channels of one measurement.

A spec with ``shots[]`` is measured shot by shot: one ``ChannelSet`` per shot, in the spec's
order (as ``babt run --histories OUT.csv`` writes ``OUT.shot1.csv`` ... ``OUT.shotN.csv``).
The diagnosis puts them side by side under the names ``shot<k>.<channel>`` (``shot2.bfd``:
shot 2's BFD), and a solve's histories (one ``Histories`` per shot, ``Result.histories``) the
same way, so each shot's channel is compared with the same shot's model history and the
residuals, their whitening and the BIC count every shot's channels together: the rounds,
the error model and the report need nothing else. The shots of one spec share the output
grid (``solver.output_interval_us``, ``t_end_us``), so the merged histories keep one.

A measurement-chain effect transforms each shot's histories on their own (its channel
patterns name the unprefixed channels), and whether a physical effect changes anything is
asked of every shot with what the earlier shots leave (``compaction`` reads the earlier impact
points, ``solver.sequence.prepare_shot``), not of the first shot only.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from ...result import Histories, Result
from ...spec import JobSpec, expand
from ..channelset import ChannelSet
from ..errors import ComparisonError

SHOT_CHANNEL = "shot{k}.{name}"


def is_sequence(spec: JobSpec | dict[str, Any]) -> bool:
    """Whether the spec (or its dump) is a shot sequence (has ``shots[]``)."""
    shots = spec.get("shots") if isinstance(spec, dict) else spec.shots
    return bool(shots)


def n_shots(spec: JobSpec | dict[str, Any]) -> int:
    shots = spec.get("shots") if isinstance(spec, dict) else spec.shots
    return len(shots) if shots else 1


def shot_channel(k: int, name: str) -> str:
    """The diagnosis's name of shot k's (1-based) channel ``name``."""
    return SHOT_CHANNEL.format(k=k, name=name)


def split_shot_channel(name: str) -> tuple[int, str]:
    """``shot2.bfd`` -> ``(2, "bfd")``."""
    head, _, rest = name.partition(".")
    if not head.startswith("shot") or not head[4:].isdigit() or not rest:
        raise ComparisonError(f"{name!r} is not a shot sequence's channel (shot<k>.<channel>)")
    return int(head[4:]), rest


def merge_measurements(measurements: Sequence[ChannelSet]) -> ChannelSet:
    """One ChannelSet holding shot k's channels as ``shot<k>.<channel>``."""
    out = ChannelSet(
        source="; ".join(m.source for m in measurements if m.source),
        format=measurements[0].format if measurements else "",
    )
    for k, m in enumerate(measurements, start=1):
        for name in m.names:
            merged = shot_channel(k, name)
            out.channels[merged] = replace(m[name], name=merged)
    return out


def merge_histories(hists: Sequence[Histories]) -> Histories:
    """One Histories holding shot k's channels as ``shot<k>.<channel>`` (one shared grid)."""
    first = hists[0]
    channels: dict[str, np.ndarray] = {}
    units: dict[str, str] = {}
    for k, h in enumerate(hists, start=1):
        if h.n != first.n or abs(h.dt_s - first.dt_s) > 1e-12 * first.dt_s:
            raise ComparisonError(f"shot {k}'s histories are not on shot 1's output grid")
        for name, values in h.channels.items():
            channels[shot_channel(k, name)] = values
            units[shot_channel(k, name)] = h.units[name]
    return Histories(first.t0_s, first.dt_s, channels, units)


def split_histories(hist: Histories, shots: int) -> list[Histories]:
    """The inverse of ``merge_histories``: one Histories per shot."""
    out = [Histories(hist.t0_s, hist.dt_s, {}, {}) for _ in range(shots)]
    for name, values in hist.channels.items():
        k, base = split_shot_channel(name)
        out[k - 1].channels[base] = values
        out[k - 1].units[base] = hist.units[name]
    return out


def as_measurement(
    spec: JobSpec | dict[str, Any], measurement: ChannelSet | Sequence[ChannelSet]
) -> ChannelSet:
    """The measurement the diagnosis reads: for a sequence, one ChannelSet per shot merged
    (``merge_measurements``; an already merged one is taken as it is); else the ChannelSet."""
    if not is_sequence(spec):
        if isinstance(measurement, ChannelSet):
            return measurement
        raise ComparisonError(
            "a list of measurements (one per shot) needs a spec with shots[]; "
            "this spec is a single shot"
        )
    if isinstance(measurement, ChannelSet):
        for name in measurement.names:
            split_shot_channel(name)
        return measurement
    n = n_shots(spec)
    if len(measurement) != n:
        raise ComparisonError(
            f"the spec has {n} shots but {len(measurement)} measurements were given "
            "(one ChannelSet per shot, in the spec's order)"
        )
    return merge_measurements(measurement)


def sequence_channels(
    spec: JobSpec | dict[str, Any], channels: list[str] | None, measurement: ChannelSet
) -> list[str]:
    """The channels to diagnose: all measured ones when None; for a sequence a channel named
    without its shot (``bfd``) stands for that channel of every shot that measured it."""
    if channels is None:
        return list(measurement.names)
    if not is_sequence(spec):
        return list(channels)
    out: list[str] = []
    for c in channels:
        if c in measurement:
            out.append(c)
            continue
        shots = [shot_channel(k, c) for k in range(1, n_shots(spec) + 1)]
        found = [s for s in shots if s in measurement]
        out.extend(found or [c])  # an unmeasured name is reported by the caller
    return out


def histories_of(result: Any, sequence: bool) -> Histories:
    """A solve's answer as the diagnosis stores it: a ``Result``, a list of ``Histories`` (one
    per shot) or one ``Histories`` (a single shot's, or a sequence's already merged)."""
    if isinstance(result, Result):
        result = result.histories if sequence else result.histories[0]
    if isinstance(result, list | tuple):
        if not sequence:
            return result[0]
        return merge_histories(result)
    return result


def transformed(
    hist: Histories,
    transform: Callable[[Histories, dict[str, float]], None],
    params: dict[str, float],
    shots: int | None,
) -> Histories:
    """A copy of ``hist`` through a measurement-chain transform; for a sequence (``shots``)
    shot by shot, each under its own channel names."""
    parts = [hist] if shots is None else split_histories(hist, shots)
    out = []
    for h in parts:
        copy_h = Histories(
            h.t0_s, h.dt_s, {k: v.copy() for k, v in h.channels.items()}, dict(h.units)
        )
        transform(copy_h, params)
        out.append(copy_h)
    return out[0] if shots is None else merge_histories(out)


def _differs(a: Any, b: Any) -> bool:
    for attr, value in vars(a).items():
        other = getattr(b, attr)
        if isinstance(value, np.ndarray) and not np.array_equal(value, other):
            return True
    pa, pb = a.plate, b.plate
    return any(not np.array_equal(getattr(pa, f), getattr(pb, f)) for f in vars(pa))


def changes_model(
    spec: JobSpec, apply: Callable[[Any, dict[str, float]], None], params: dict[str, float]
) -> bool:
    """Whether a physical effect edits anything of the built arrays of any shot (no solve).

    Each shot of a sequence is built as the sequence builds it, with the earlier impact
    points recorded (``solver.sequence.prepare_shot``; the earlier shots' dents and damage are
    not solved for, they are the same with and without the effect here).
    """
    from ...model import build_shot
    from ...sequence import new_memory, prepare_shot

    expanded = expand(spec)
    shots = expanded.shot_list()
    memory = new_memory(expanded)
    for shot in shots:
        centre = (shot.offset_x_mm * 1e-3, shot.offset_y_mm * 1e-3)
        a = build_shot(expanded, shot, centre)
        if expanded.shots:
            prepare_shot(a, memory, centre, expanded)
        b = copy.deepcopy(a)
        apply(b, params)
        if _differs(a, b):
            return True
        memory.points.append(centre)
    return False
