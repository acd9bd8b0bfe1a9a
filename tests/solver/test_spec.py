"""The job spec of SPEC.md: the paper's four specs, every rule, the canonical hash."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from solver.errors import SpecError
from solver.spec import canonical_json, expand, parse_spec, spec_sha256

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
PAPER = ["paper_b1", "paper_b1_expanded", "paper_free_standing", "paper_filling_block"]


@pytest.mark.parametrize("name", PAPER)
def test_paper_specs_are_accepted_as_they_are(name):
    spec = parse_spec((EXAMPLES / f"{name}.json").read_text())
    assert spec.projectile.velocity_m_s == 872.1


def test_expanded_b1_hashes_like_b1():
    short = parse_spec((EXAMPLES / "paper_b1.json").read_text())
    full = parse_spec((EXAMPLES / "paper_b1_expanded.json").read_text())
    assert spec_sha256(short) == spec_sha256(full)
    assert expand(short).armor.layers[0].tile_mm == 50.0


def test_name_is_not_part_of_the_hash_but_physics_is():
    base = json.loads((EXAMPLES / "paper_b1.json").read_text())
    renamed = dict(base, name="another name")
    faster = json.loads(json.dumps(base))
    faster["projectile"]["velocity_m_s"] = 900.0
    h = spec_sha256(parse_spec(base))
    assert spec_sha256(parse_spec(renamed)) == h
    assert spec_sha256(parse_spec(faster)) != h


def test_canonical_form_is_rfc8785_sorted_compact():
    text = canonical_json(parse_spec((EXAMPLES / "paper_b1.json").read_text())).decode()
    assert " " not in text.replace("type53_api", "")
    keys = list(json.loads(text))
    assert keys == sorted(keys)
    assert "name" not in json.loads(text)


BAD = [
    ({"projectile": {"velocity_m_s": 800, "colour": "red"}}, "projectile.colour"),
    ({"projectile": {"velocity_m_s": 3000}}, "projectile.velocity_m_s"),
    ({"projectile": {"velocity_m_s": "800"}}, "projectile.velocity_m_s"),
    ({"projectile": {"velocity_m_s": 800, "obliquity_deg": 61}}, "projectile.obliquity_deg"),
    ({"projectile": {"velocity_m_s": 800, "preset": "m80"}}, "projectile.preset"),
    ({"projectile": {"velocity_m_s": 800}, "armor": {"standoff_mm": 51}}, "armor.standoff_mm"),
    (
        {
            "projectile": {"velocity_m_s": 800},
            "armor": {
                "layers": [
                    {"material": "steel", "thickness_mm": 5, "width_mm": 100, "height_mm": 100}
                ]
            },
        },
        "armor.layers[0].material",
    ),
    (
        {"projectile": {"velocity_m_s": 800}, "impact_site": {"materials": {"liver": "muscle"}}},
        "impact_site.materials",
    ),
    ({"projectile": {"velocity_m_s": 800}, "effects": [{"name": "no_such_effect"}]}, "effects[0]"),
    ({"projectile": {"velocity_m_s": 800}, "solver": {"mesh_scale": 0.1}}, "solver.mesh_scale"),
    (
        {"projectile": {"velocity_m_s": 800}, "solver": {"contact_penalty_scale": 8}},
        "solver.contact_penalty_scale",
    ),
    ({"projectile": {"velocity_m_s": 800}, "shots": []}, "shots"),
    (
        {"projectile": {"velocity_m_s": 800}, "shots": [{"velocity_m_s": 800, "offset_x_mm": 200}]},
        "(body)",
    ),
    ({"projectile": {"velocity_m_s": 800}, "name": "x" * 201}, "name"),
    ({"armor": {}}, "projectile"),
]


@pytest.mark.parametrize(("body", "field"), BAD)
def test_bad_specs_name_the_field(body, field):
    with pytest.raises(SpecError) as info:
        parse_spec(body)
    assert info.value.field == field, str(info.value)


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity"])
def test_nan_and_infinity_are_refused(literal):
    with pytest.raises(SpecError, match="not a JSON number"):
        parse_spec(f'{{"projectile": {{"velocity_m_s": {literal}}}}}')


def test_rib_cage_override_is_accepted():
    spec = parse_spec(
        {
            "projectile": {"velocity_m_s": 872.1},
            "impact_site": {"materials": {"rib_cage": "muscle"}},
        }
    )
    assert expand(spec).impact_site.materials == {"rib_cage": "muscle"}


def test_vc_filter_is_optional_and_only_a_spec_that_asks_hashes_differently():
    base = json.loads((EXAMPLES / "paper_b1.json").read_text())
    h = spec_sha256(parse_spec(base))
    assert "vc_filter_cfc" not in expand(parse_spec(base)).canonical()["impact_site"]
    asked = json.loads(json.dumps(base))
    asked["impact_site"]["vc_filter_cfc"] = 180
    spec = parse_spec(asked)
    assert expand(spec).impact_site.vc_filter_cfc == 180
    assert spec_sha256(spec) != h
    asked["impact_site"]["vc_filter_cfc"] = 123  # not an SAE J211 class
    with pytest.raises(SpecError) as info:
        parse_spec(asked)
    assert info.value.field == "impact_site.vc_filter_cfc", str(info.value)
