"""What the result page and the run report show of a result (RESULT.md): the headline numbers,
the VClocal risk verdict, the attenuation chain, the energy ledger and the paper's values."""

from __future__ import annotations

from functools import cache
from importlib import resources
from typing import Any

from solver.outputs.paper_compare import compare_with_paper
from solver.spec import parse_spec, spec_sha256

PAPER_SETUPS = {
    "am50_right_anterior": ("thorax", "paper_b1.json"),
    "free_standing_frame": ("free_standing", "paper_free_standing.json"),
    "filling_block": ("filling_block", "paper_filling_block.json"),
}
"""Impact site -> the paper's set-up it stands for and the paper's spec of that set-up."""


def get(summary: Any, pointer: str) -> Any:
    node = summary
    for part in pointer.strip("/").split("/"):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def headline(summary: dict[str, Any]) -> list[dict[str, Any]]:
    """The numbers an engineer reads first, with their units (absent ones left out)."""
    rows = [
        ("BFD peak", "/bfd/peak_mm", "mm"),
        ("BFD time to peak", "/bfd/time_to_peak_us", "us"),
        ("Back face bulges (BFD 1 mm)", "/bfd/bulge_onset_us", "us"),
        ("Filling indentation", "/bfd/indentation_mm", "mm"),
        ("VClocal max", "/vc_local/vc_max_m_s", "m/s"),
        ("Max compression", "/vc_local/max_compression_mm", "mm"),
        ("Max compression ratio", "/vc_local/max_compression_ratio_pct", "%"),
        ("Peak compression velocity", "/vc_local/max_compression_velocity_m_s", "m/s"),
        ("Risk of AIS 4+", "/vc_local/risk/p_ais4_plus", "%"),
        ("Energy balance error", "/energy/balance_error_pct", "%"),
    ]
    out = []
    for label, pointer, unit in rows:
        value = get(summary, pointer)
        if value is None:
            continue
        if pointer.endswith("p_ais4_plus"):
            value = 100.0 * float(value)
        out.append({"label": label, "value": value, "unit": unit, "pointer": pointer})
    return out


def verdict(summary: dict[str, Any]) -> dict[str, Any] | None:
    """VClocal,max against the curve's thresholds (1.0 m/s: 25 %, 1.3 m/s: 50 % risk of AIS
    4+), with the curve's caveat; None for a set-up without a body."""
    vc = get(summary, "/vc_local/vc_max_m_s")
    risk = get(summary, "/vc_local/risk")
    if vc is None or not isinstance(risk, dict):
        return None
    thresholds = sorted(risk.get("thresholds") or [], key=lambda t: t.get("vc_m_s", 0))
    exceeded = [t for t in thresholds if t.get("exceeded")]
    if not exceeded:
        shown = ", ".join(f"{t['vc_m_s']:g} m/s" for t in thresholds)
        level, text = "low", f"VClocal,max {vc:.3g} m/s is below every threshold ({shown})"
    else:
        top = exceeded[-1]
        level = "high" if top is thresholds[-1] else "elevated"
        text = (
            f"VClocal,max {vc:.3g} m/s is above {top['vc_m_s']:g} m/s, the threshold of "
            f"{top['risk_pct']:g} % risk of AIS 4+"
        )
    curve = risk.get("curve") or {}
    return {
        "level": level,
        "text": text,
        "vc_m_s": vc,
        "p_pct": 100.0 * float(risk.get("p_ais4_plus") or 0.0),
        "thresholds": thresholds,
        "caveat": curve.get("note"),
        "curve_name": curve.get("name"),
        "curve_source": curve.get("source"),
        "formula": curve.get("formula"),
    }


def attenuation_chain(summary: dict[str, Any]) -> list[dict[str, Any]] | None:
    """Rib cage -> sternum -> lung -> heart: each stage's peak (MPa) and what the result says
    of its attenuation; None without a thorax."""
    att = summary.get("attenuation") or {}
    peaks = summary.get("peaks") or {}

    def peak_mpa(channel: str) -> float | None:
        p = peaks.get(channel) or {}
        return None if p.get("max") is None else float(p["max"]) * 1e-6

    if "rib.stress" not in peaks:
        return None
    rib = peak_mpa("rib.stress")
    stages = [
        ("Rib cage", "rib.stress", "peak stress", None, "the chain's reference"),
        (
            "Sternum",
            "sternum.back.pressure",
            "peak back pressure",
            att.get("sternum_back_to_front_pressure_pct"),
            "back / front pressure",
        ),
        (
            "Right lung",
            "right_lung.stress",
            "peak stress",
            att.get("right_lung_stress_attenuation_pct"),
            "stress attenuation",
        ),
        (
            "Heart",
            "heart.stress",
            "peak stress",
            att.get("heart_stress_attenuation_pct"),
            "stress attenuation",
        ),
    ]
    out = []
    for name, channel, what, pct, meaning in stages:
        value = peak_mpa(channel)
        out.append(
            {
                "name": name,
                "channel": channel,
                "what": what,
                "peak_mpa": value,
                "pct": pct,
                "meaning": meaning,
                "fraction": (value / rib) if value is not None and rib else None,
            }
        )
    return out


ENERGY_SLOTS = (
    ("initial_j", "initial (projectile at contact)"),
    ("kinetic_j", "kinetic"),
    ("internal_j", "internal (strain)"),
    ("viscous_j", "bulk viscosity"),
    ("hourglass_j", "hourglass"),
    ("contact_j", "contact"),
    ("eroded_j", "eroded"),
    ("drawin_friction_j", "draw-in friction"),
    ("external_j", "external work"),
    ("work_on_target_j", "work on the target"),
    ("absorbed_by_structure_j", "absorbed by the structure"),
)


def energy_ledger(summary: dict[str, Any]) -> list[dict[str, Any]]:
    energy = summary.get("energy") or {}
    return [
        {"slot": slot, "label": label, "value_j": energy[slot]}
        for slot, label in ENERGY_SLOTS
        if energy.get(slot) is not None
    ]


@cache
def _paper_spec_hash(file: str) -> str:
    text = resources.files("solver").joinpath("data", "paper_specs", file).read_text("utf-8")
    return spec_sha256(parse_spec(text))


def paper_rows(summary: dict[str, Any]) -> dict[str, Any] | None:
    """The paper's values beside this result's for the set-up its impact site stands for, and
    whether the run is the paper's own case (the same spec hash); None for another site."""
    site = get(summary, "/setup/impact_site")
    if site not in PAPER_SETUPS:
        return None
    setup, file = PAPER_SETUPS[site]
    summaries: dict[str, Any] = {"thorax": None, "free_standing": None, "filling_block": None}
    summaries[setup] = summary
    rows = [r for r in compare_with_paper(**summaries) if r.get("setup") == setup]
    is_case = get(summary, "/provenance/spec_sha256") == _paper_spec_hash(file)
    return {"setup": setup, "rows": rows, "is_paper_case": is_case, "spec_file": file}
