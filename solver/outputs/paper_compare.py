"""Compare the summaries of the paper's three set-ups with its numbers (the acceptance table).

Paper: Gui, Zhu et al., CMES 148(1) 2026; numbers from ``solver/data/paper_targets.json`` (a copy
of the project's reference targets). Bands are the project's acceptance bands:

- insert alone (free_standing): BFD peak in 37-60 mm; time to peak 1000-1300 us;
- insert on the filling block: indentation 58.5-60.1 mm widened by 10 % (52.7-66.1 mm);
- insert on the thorax: VClocal,max 0.249 m/s +-25 %; max compression 1.22 mm +-30 %; peak
  compression velocity 17.24 m/s +-30 % at 62 +-30 us (read as +-30 us); attenuation 39.3, 65.3
  and 82.2 % +-6 points; stage III order costal cartilage, right lung (48 us), heart (72 us).

Paper times on its FE clock are moved to ours by subtracting its contact time (8 us). ``error`` is
value - paper_value in the quantity's unit (None when either is missing); ``pass`` is False when
the value is missing.
"""

from __future__ import annotations

import json
from importlib import resources
from typing import Any

PAPER_TARGETS_FILE = "paper_targets.json"
# the insert-alone time to peak: the test's 1100 us +- 200 us (the paper gives no band) [A]
BFD_TIME_BAND_US = (1000.0, 1300.0)
STAGE_III_ORDER_CHANNELS = (
    "costal_cartilage.front.pressure",
    "right_lung.pressure",
    "heart.pressure",
)
STAGE_III_ORDER_EVENTS = (
    "costal_cartilage_local_pressure",
    "right_lung_pressure_rise",
    "heart_pressure_concentration",
)


PAPER_SPEC_FILES = {
    "thorax": "paper_b1.json",
    "free_standing": "paper_free_standing.json",
    "filling_block": "paper_filling_block.json",
}  # the paper's three set-ups, shipped under solver/data/paper_specs


def load_paper_specs() -> dict[str, dict[str, Any]]:
    """The paper's three set-ups' specs as JSON objects, by set-up name (not yet parsed)."""
    folder = resources.files("solver").joinpath("data", "paper_specs")
    return {
        k: json.loads(folder.joinpath(f).read_text("utf-8")) for k, f in PAPER_SPEC_FILES.items()
    }


def load_paper_targets() -> dict[str, Any]:
    """The paper's numbers shipped with the solver (``solver/data/paper_targets.json``)."""
    text = resources.files("solver").joinpath("data", PAPER_TARGETS_FILE).read_text("utf-8")
    return json.loads(text)


def _get(summary: dict[str, Any] | None, pointer: str) -> Any:
    """Value at a JSON pointer such as ``/bfd/peak_mm`` (None when any part is missing)."""
    node: Any = summary
    for part in pointer.strip("/").split("/"):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def _row(
    quantity: str,
    setup: str,
    pointer: str,
    unit: str,
    value: Any,
    paper_value: float | None,
    band: list[float],
    note: str = "",
) -> dict[str, Any]:
    number = value if isinstance(value, int | float) and not isinstance(value, bool) else None
    error = None if number is None or paper_value is None else number - paper_value
    passed = number is not None and band[0] <= number <= band[1]
    return {
        "quantity": quantity,
        "setup": setup,
        "pointer": pointer,
        "unit": unit,
        "value": number,
        "paper_value": paper_value,
        "error": error,
        "band": band,
        "pass": passed,
        "note": note,
    }


def indentation_band_mm(ind: dict[str, Any]) -> list[float]:
    """The filling-block indentation band: FE 58.52 to test 60.08 mm widened by 10 % each way
    (paper_targets.json ``filling_indentation``)."""
    return [0.9 * float(ind["fe_mm"]), 1.1 * float(ind["test_mean_mm"])]


def _relative_band(centre: float, fraction: float) -> list[float]:
    return [centre * (1.0 - fraction), centre * (1.0 + fraction)]


def compare_with_paper(
    *,
    thorax: dict[str, Any] | None,
    free_standing: dict[str, Any] | None,
    filling_block: dict[str, Any] | None,
    targets: dict[str, Any] | None = None,
) -> list[dict[str, Any]]:
    """Rows ``{quantity, setup, pointer, unit, value, paper_value, error, band, pass, note}`` of
    the paper's table, from the summaries of the three set-ups (``targets`` defaults to the
    shipped copy)."""
    tg = load_paper_targets() if targets is None else targets
    fe_offset_us = float(tg["clock"]["t_contact_fe_us"])
    vc = tg["vc_local"]
    att = tg["attenuation_pct"]
    ind = tg["filling_indentation"]
    rows = [
        _row(
            "bfd_peak_mm",
            "free_standing",
            "/bfd/peak_mm",
            "mm",
            _get(free_standing, "/bfd/peak_mm"),
            None,
            [float(x) for x in tg["bfd"]["peak_band_mm"]],
            "the paper does not state the peak; band from its NRMSE reading",
        ),
        _row(
            "bfd_time_to_peak_us",
            "free_standing",
            "/bfd/time_to_peak_us",
            "us",
            _get(free_standing, "/bfd/time_to_peak_us"),
            float(tg["bfd"]["time_to_peak_us_test"]),
            list(BFD_TIME_BAND_US),
            "test value, taken from contact",
        ),
        _row(
            "filling_indentation_mm",
            "filling_block",
            "/bfd/indentation_mm",
            "mm",
            _get(filling_block, "/bfd/indentation_mm"),
            float(ind["test_mean_mm"]),
            indentation_band_mm(ind),
            "paper value is the test mean; band is FE 58.52 to test 60.08 mm, +-10 %",
        ),
        _row(
            "vc_local_max_m_s",
            "thorax",
            "/vc_local/vc_max_m_s",
            "m/s",
            _get(thorax, "/vc_local/vc_max_m_s"),
            float(vc["vc_max_m_s"]),
            _relative_band(float(vc["vc_max_m_s"]), 0.25),
        ),
        _row(
            "max_compression_mm",
            "thorax",
            "/vc_local/max_compression_mm",
            "mm",
            _get(thorax, "/vc_local/max_compression_mm"),
            float(vc["max_compression_mm"]),
            _relative_band(float(vc["max_compression_mm"]), 0.30),
        ),
        _row(
            "max_compression_velocity_m_s",
            "thorax",
            "/vc_local/max_compression_velocity_m_s",
            "m/s",
            _get(thorax, "/vc_local/max_compression_velocity_m_s"),
            float(vc["max_compression_velocity_m_s"]),
            _relative_band(float(vc["max_compression_velocity_m_s"]), 0.30),
        ),
    ]
    t_vel = float(vc["time_of_max_velocity_us"]) - fe_offset_us
    rows.append(
        _row(
            "time_of_max_velocity_us",
            "thorax",
            "/vc_local/time_of_max_velocity_us",
            "us",
            _get(thorax, "/vc_local/time_of_max_velocity_us"),
            t_vel,
            [t_vel - 30.0, t_vel + 30.0],
            "paper FE 70 us less 8 us contact offset; band read as +-30 us",
        )
    )
    for key in (
        "sternum_back_to_front_pressure_pct",
        "right_lung_stress_attenuation_pct",
        "heart_stress_attenuation_pct",
    ):
        target = float(att[key])
        rows.append(
            _row(
                key,
                "thorax",
                f"/attenuation/{key}",
                "%",
                _get(thorax, f"/attenuation/{key}"),
                target,
                [target - 6.0, target + 6.0],
                "+-6 percentage points",
            )
        )
    rows.append(_stage_iii_order_row(thorax, tg, fe_offset_us))
    summaries = {"thorax": thorax, "free_standing": free_standing, "filling_block": filling_block}
    for row in rows:
        _mark_tangled(row, summaries.get(row["setup"]))
    return rows


def _mark_tangled(row: dict[str, Any], summary: dict[str, Any] | None) -> None:
    """A reading from a run whose body mesh tangled (``/mesh_quality``, report.py) does not
    pass, whatever its value: the nodes it reads are no longer a valid mesh."""
    quality = (summary or {}).get("mesh_quality") or {}
    if quality.get("valid", True):
        return
    row["pass"] = False
    first = quality.get("tangled_first_seen_us")
    when = f", first seen at {first:.0f} us" if isinstance(first, int | float) else ""
    text = f"the body mesh tangled ({quality.get('tangled_elements_max')} elements{when})"
    row["note"] = f"{row['note']}; {text}" if row["note"] else text


def _stage_iii_order_row(
    thorax: dict[str, Any] | None, tg: dict[str, Any], fe_offset_us: float
) -> dict[str, Any]:
    """Stage III order: onsets (first time above 10 % of max, ``/peaks/<ch>/t_onset_us``) of the
    costal-cartilage, right-lung and heart pressures must come in that order."""
    onsets = [_get(thorax, f"/peaks/{ch}/t_onset_us") for ch in STAGE_III_ORDER_CHANNELS]
    events = tg["stage_III_events_us"]
    paper = [float(events[e]) - fe_offset_us for e in STAGE_III_ORDER_EVENTS]
    complete = all(isinstance(t, int | float) for t in onsets)
    in_order = complete and onsets[0] < onsets[1] < onsets[2]
    return {
        "quantity": "stage_III_order",
        "setup": "thorax",
        "pointer": "/peaks/<channel>/t_onset_us",
        "unit": "us",
        "value": onsets,
        "paper_value": paper,
        "error": [t - p for t, p in zip(onsets, paper, strict=True)] if complete else None,
        "band": "costal cartilage < right lung < heart (onset times)",
        "pass": bool(in_order),
        "note": "channels: " + ", ".join(STAGE_III_ORDER_CHANNELS),
    }
