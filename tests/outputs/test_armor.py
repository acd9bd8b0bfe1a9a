"""solver.outputs.armor: areal density from the material presets, the calibrated envelope
derived from the paper's specs and the trend checks, and summarize's armour inputs."""

from __future__ import annotations

import json
from importlib import resources

import numpy as np
import pytest

from solver import presets
from solver.outputs import summarize
from solver.outputs.armor import (
    TREND_CHECKS,
    areal_density,
    calibrated_envelope,
    envelope,
    spec_armor_outputs,
)
from solver.result import Histories
from solver.spec import parse_spec

PAPER_LAYERS = [
    {"material": "sic", "thickness_mm": 10.0},
    {"material": "uhmwpe", "thickness_mm": 12.0},
]


def test_areal_density_is_thickness_times_the_presets_density() -> None:
    rho_sic = presets.parameters("materials", "sic")["density_kg_m3"]
    rho_pe = presets.parameters("materials", "uhmwpe")["density_kg_m3"]
    a = areal_density(PAPER_LAYERS)
    assert a["areal_density_kg_m2"] == pytest.approx(0.010 * rho_sic + 0.012 * rho_pe)
    assert a["areal_density_kg_m2"] == pytest.approx(43.79)  # 3215 and 970 kg/m3
    assert [layer["areal_density_kg_m2"] for layer in a["layers"]] == pytest.approx([32.15, 11.64])
    assert a["thickness_mm"] == pytest.approx(22.0)
    thicker = areal_density([PAPER_LAYERS[0], {"material": "uhmwpe", "thickness_mm": 24.0}])
    assert thicker["areal_density_kg_m2"] - a["areal_density_kg_m2"] == pytest.approx(
        0.012 * rho_pe
    )
    with pytest.raises(KeyError):
        areal_density([{"material": "steel", "thickness_mm": 5.0}])


def test_the_envelope_comes_from_the_paper_specs_and_the_trend_checks() -> None:
    folder = resources.files("solver").joinpath("data", "paper_specs")
    specs = [json.loads(p.read_text()) for p in folder.iterdir() if p.name.endswith(".json")]
    velocities = [s["projectile"]["velocity_m_s"] for s in specs]
    env = calibrated_envelope()
    assert env["velocity_m_s"] == [min(velocities), max(TREND_CHECKS["velocity_m_s"], *velocities)]
    assert env["strike_face"] == {"material": "sic", "thickness_mm": [10.0, 10.0]}
    assert env["backing"] == {"material": "uhmwpe", "thickness_mm": [12.0, 16.0]}
    assert env["layers"] == [2] and "paper_specs" in env["source"]


def test_inputs_inside_and_outside_the_envelope() -> None:
    inside = envelope(872.1, PAPER_LAYERS)
    assert inside["extrapolated"] is False and inside["outside"] == []
    assert inside["inputs"]["projectile.velocity_m_s"]["range"] == [872.1, 950.0]
    assert envelope(950.0, [PAPER_LAYERS[0], {"material": "uhmwpe", "thickness_mm": 16.0}])[
        "extrapolated"
    ] is False  # fmt: skip
    fast = envelope(1000.0, PAPER_LAYERS)
    assert fast["extrapolated"] is True and fast["outside"] == ["projectile.velocity_m_s"]
    thin = envelope(900.0, [{"material": "sic", "thickness_mm": 8.0}, PAPER_LAYERS[1]])
    assert thin["outside"] == ["armor.layers[0].thickness_mm"]
    swapped = envelope(900.0, [PAPER_LAYERS[1], PAPER_LAYERS[0]])
    assert "armor.layers[0].material" in swapped["outside"]
    assert "armor.layers[1].material" in swapped["outside"]
    three = envelope(900.0, [PAPER_LAYERS[0], PAPER_LAYERS[0], PAPER_LAYERS[1]])
    assert set(three["outside"]) == {
        "armor.layers",
        "armor.layers[1].thickness_mm",
        "armor.layers[1].material",
    }
    assert three["inputs"]["armor.layers[1].thickness_mm"]["range"] is None


def test_a_specs_armour_outputs_expand_its_preset_and_take_shot_one() -> None:
    spec = json.loads(resources.files("solver").joinpath("data", "paper_specs",
                                                          "paper_b1.json").read_text())  # fmt: skip
    out = spec_armor_outputs(parse_spec(spec))
    assert out["armor"]["areal_density_kg_m2"] == pytest.approx(43.79)
    assert out["envelope"]["extrapolated"] is False
    spec["shots"] = [{"velocity_m_s": 1100.0}]
    assert spec_armor_outputs(parse_spec(spec))["envelope"]["outside"] == [
        "projectile.velocity_m_s"
    ]


def test_summarize_adds_armor_and_envelope_only_when_given_the_layers() -> None:
    t = np.arange(200) * 1e-6
    h = Histories(0.0, 1e-6, {"bfd": 0.02 * np.sin(np.pi * t / 4e-4) ** 2})
    plain = summarize(h, site_preset="free_standing_frame", d0_mm=None)
    assert "armor" not in plain and "envelope" not in plain
    s = summarize(
        h,
        site_preset="free_standing_frame",
        d0_mm=None,
        armor_layers=PAPER_LAYERS,
        velocity_m_s=1000.0,
    )
    assert s["armor"]["areal_density_kg_m2"] == pytest.approx(43.79)
    assert s["envelope"]["extrapolated"] is True
    assert {k: v for k, v in s.items() if k not in ("armor", "envelope")} == plain
