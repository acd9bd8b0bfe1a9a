"""The paper's table (``solver/data/paper_targets.json``) as a measurement of scalars.

One scalar per row of ``babt paper`` (``solver.outputs.paper_compare.compare_with_paper``,
whose rows name the set-up, the result pointer, the unit, the paper's value and the band): the
row's band read as +-2 sigma (``band``: the value is its middle and sigma a quarter of its
width, so a model value inside the band is one within 2 sigma, as ``babt paper`` counts a row
in band; the paper's own value, where the band is not centred on it, is named in ``source``),
and its set-up. The stage-III row is an ``order`` of the onsets of the channels
``paper_compare.STAGE_III_ORDER_CHANNELS`` (``/peaks/<channel>/t_onset_us``) with margin 0;
its sigma [A] is half the paper's smallest gap between those events (2 us: 46 and 48 us on
our clock), the gap read as 2 sigma as a band is, so that the order's shortfall is counted on
the events' own time scale.
"""

from __future__ import annotations

from typing import Any

from ..outputs.paper_compare import (
    STAGE_III_ORDER_CHANNELS,
    compare_with_paper,
    load_paper_targets,
)
from .channelset import ChannelSet
from .scalars import Scalar, check_names, parse_scalar

PAPER_SOURCE = "Gui, Zhu et al., CMES 148(1) 2026 (paper_targets.json)"
ORDER_ROW = "stage_III_order"


def paper_scalars_json(targets: dict[str, Any] | None = None) -> list[dict[str, Any]]:
    """The JSON form (FORMATS.md) of the paper's rows as scalars."""
    tg = load_paper_targets() if targets is None else targets
    rows = compare_with_paper(thorax=None, free_standing=None, filling_block=None, targets=tg)
    out: list[dict[str, Any]] = []
    source = str(tg.get("source") or PAPER_SOURCE)
    for row in rows:
        if row["quantity"] == ORDER_ROW:
            paper = sorted(float(t) for t in row["paper_value"])
            gap = min(b - a for a, b in zip(paper[:-1], paper[1:], strict=True))
            out.append({
                "name": ORDER_ROW,
                "kind": "order",
                "setup": row["setup"],
                "events": [{"pointer": f"/peaks/{ch}/t_onset_us"}
                           for ch in STAGE_III_ORDER_CHANNELS],
                "value": 0.0,
                "unit": "us",
                "sigma": gap / 2.0,
                "source": f"{source}: {row['band']}"[:255],
            })  # fmt: skip
            continue
        lo, hi = (float(x) for x in row["band"])
        notes = [str(row["note"])] if row.get("note") else []
        if row["paper_value"] is not None:
            notes.insert(0, f"paper value {row['paper_value']:g} {row['unit']}")
        item = {
            "name": row["quantity"],
            "kind": "pointer",
            "setup": row["setup"],
            "pointer": row["pointer"],
            "unit": row["unit"],
            "band": [lo, hi],
            "source": (source + (": " + "; ".join(notes) if notes else ""))[:255],
        }
        out.append(item)
    return out


def paper_scalars(targets: dict[str, Any] | None = None) -> list[Scalar]:
    """The paper's rows as ``Scalar`` objects (``paper_scalars_json`` parsed)."""
    data = paper_scalars_json(targets)
    scalars = [parse_scalar(d, f"scalars[{i}]", file="paper_targets.json")
               for i, d in enumerate(data)]  # fmt: skip
    check_names(scalars, "paper_targets.json")
    return scalars


def paper_scalar_measurement(targets: dict[str, Any] | None = None) -> ChannelSet:
    """The paper's table as a measurement of scalars only (no channels)."""
    return ChannelSet(source="paper_targets.json", format="scalars", scalars=paper_scalars(targets))
