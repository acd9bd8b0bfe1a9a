"""Risk curve: the default logistic passes through its two reference points."""

import pytest

from solver.outputs import DEFAULT_RISK_CURVE, risk_curve, risk_curves, risk_probability
from solver.outputs.risk import risk_summary


def test_default_curve_passes_through_its_reference_points():
    curve = risk_curve(DEFAULT_RISK_CURVE)
    assert 100 * risk_probability(curve, 1.0) == pytest.approx(25.0, abs=0.5)
    assert 100 * risk_probability(curve, 1.3) == pytest.approx(50.0, abs=0.5)
    for th in curve["thresholds"]:
        assert 100 * risk_probability(curve, th["vc_m_s"]) == pytest.approx(th["risk_pct"], abs=0.5)


def test_default_curve_is_labelled_as_derived_and_local():
    curve = risk_curve(DEFAULT_RISK_CURVE)
    assert "not a published fit" in curve["source"].lower()
    assert "local" in curve["note"].lower() and "whole-thorax" in curve["note"].lower()
    assert curve["coefficients"] == {"a": 4.7607, "b": 3.6620}


def test_probability_is_monotonic_and_bounded():
    curve = risk_curve(DEFAULT_RISK_CURVE)
    ps = [risk_probability(curve, vc) for vc in (-500.0, 0.0, 0.249, 1.0, 1.3, 3.0, 500.0)]
    assert ps == sorted(ps)
    assert 0.0 <= ps[0] and ps[-1] <= 1.0


@pytest.mark.parametrize(
    ("vc_max", "flags"),
    [(0.249, [False, False]), (1.1, [True, False]), (1.5, [True, True])],
)
def test_threshold_flags(vc_max, flags):
    r = risk_summary(vc_max, DEFAULT_RISK_CURVE)
    assert [th["vc_m_s"] for th in r["thresholds"]] == [1.0, 1.3]
    assert [th["risk_pct"] for th in r["thresholds"]] == [25.0, 50.0]
    assert [th["exceeded"] for th in r["thresholds"]] == flags
    assert r["curve"]["name"] == DEFAULT_RISK_CURVE
    assert {"name", "source", "formula", "note"} <= set(r["curve"])


def test_unknown_curve_raises():
    assert DEFAULT_RISK_CURVE in risk_curves()
    with pytest.raises(ValueError, match="known"):
        risk_curve("no_such_curve")
