"""The effect catalog: every entry documented and bounded, off = baseline exactly, on changes
what it claims and nothing else, out-of-range parameters refused by the spec."""

from __future__ import annotations

from fnmatch import fnmatch

import numpy as np
import pytest
from effect_cases import DIAGNOSTIC_CHANNELS, fast_spec, probe_params, run_fast

from solver.effects import catalog
from solver.errors import SpecError
from solver.spec import parse_spec, with_effects

REQUIRED = (
    "armor_body_gap",
    "laminate_delamination",
    "cavity_gaps",
    "tissue_viscoelasticity",
    "strain_rate_hardening",
    "curvature_mismatch",
    "edge_support",
    "trauma_pad",
    "sensor_interface",
    "accelerometer_mount",
    "compaction",
    "volumetric_locking",
    "fluid_viscosity",
    "reference_lung",
    "foam_heart",
)
BUILTIN = [name for name in REQUIRED]
SINGLE_SHOT = [name for name in REQUIRED if name != "compaction"]  # compaction: prior hits


def claimed(effect, channel: str) -> bool:
    return any(fnmatch(channel, pattern) for pattern in effect.channels)


def test_catalog_holds_the_fifteen_builtin_effects():
    assert set(REQUIRED) <= set(catalog())


@pytest.mark.parametrize("name", BUILTIN)
def test_effect_is_documented_and_bounded(name):
    e = catalog()[name]
    assert e.summary and e.mechanism and e.equations and e.source and e.channels
    assert e.kind in ("physical", "measurement", "reference_model")
    if e.kind in ("physical", "reference_model"):
        assert e.apply is not None and e.transform is None
    else:
        assert e.transform is not None and e.apply is None
    assert e.params
    for p in e.params:
        assert p.unit and p.source
        assert p.min < p.max and p.min <= p.default <= p.max


@pytest.mark.parametrize("name", BUILTIN)
def test_off_state_is_the_baseline_bit_for_bit(name):
    base = run_fast().histories[0].channels
    off = run_fast([(name, {})]).histories[0].channels
    assert set(off) == set(base)
    for channel, values in base.items():
        assert np.array_equal(off[channel], values), channel


@pytest.mark.parametrize("name", SINGLE_SHOT)
def test_on_changes_what_it_claims_and_nothing_else(name):
    effect = catalog()[name]
    base = run_fast().histories[0].channels
    on = run_fast([(name, probe_params(effect))]).histories[0].channels
    for channel, values in base.items():
        if not claimed(effect, channel):
            assert np.array_equal(on[channel], values), f"{name} changed unclaimed {channel}"
    changed = [c for c in DIAGNOSTIC_CHANNELS if claimed(effect, c)]
    assert changed
    for channel in changed:
        span = np.ptp(base[channel])
        assert np.max(np.abs(on[channel] - base[channel])) > 1e-3 * span, channel


def test_measurement_effects_leave_bfd_unchanged():
    base = run_fast().histories[0].channels["bfd"]
    for name, effect in catalog().items():
        if effect.kind == "measurement":
            on = run_fast([(name, probe_params(effect, 0.5))]).histories[0].channels["bfd"]
            assert np.array_equal(on, base), name


@pytest.mark.parametrize("name", BUILTIN)
def test_out_of_range_parameters_are_refused(name):
    p = catalog()[name].params[0]
    spec = fast_spec()
    for bad in (p.max + 0.1 * (p.max - p.min), p.min - 0.1 * (p.max - p.min)):
        with pytest.raises(SpecError, match=p.name):
            with_effects(spec, [(name, {p.name: bad})])
    with pytest.raises(SpecError, match="no parameter"):
        with_effects(spec, [(name, {"not_a_parameter": 1.0})])


def test_effects_go_into_provenance_with_their_version():
    effect = catalog()["armor_body_gap"]
    r = run_fast([("armor_body_gap", probe_params(effect))])
    used = r.summary["provenance"]["effects"]
    assert used == [{"name": "armor_body_gap", "params": {"gap_mm": 5.0}, "version": "builtin"}]


def test_an_effect_named_twice_is_refused():
    data = fast_spec().model_dump(exclude_none=True)
    data["effects"] = [{"name": "armor_body_gap"}, {"name": "armor_body_gap"}]
    with pytest.raises(SpecError):
        parse_spec(data)
