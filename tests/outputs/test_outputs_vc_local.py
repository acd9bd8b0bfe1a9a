"""VClocal on an analytic compression history D(t) = D_max sin^2(pi t / T).

Known answers: max D = D_max at T/2; max dD/dt = pi D_max / T at T/4; VC(t) = dD/dt D/D0 peaks at
t = T/3 (tan^2(pi t/T) = 3) with VC_max = (3 sqrt(3)/8) pi D_max^2 / (T D0).
"""

import math

import numpy as np
import pytest

from solver.outputs import vc_local_history
from solver.outputs.vc_local import vc_local_summary
from solver.result import Histories

D_MAX_M = 1.22e-3
D0_MM = 33.71
PERIOD_S = 200e-6
DT_S = 0.1e-6


def sine_squared_histories(rigid_shift_m: float = 2e-3) -> Histories:
    t = np.arange(0.0, PERIOD_S + DT_S / 2, DT_S)
    d = D_MAX_M * np.sin(np.pi * t / PERIOD_S) ** 2
    inner = rigid_shift_m * t / PERIOD_S  # a rigid motion of both surfaces must not count
    return Histories(0.0, DT_S, {"muscle.outer.disp": inner + d, "muscle.inner.disp": inner})


def test_vc_summary_matches_the_analytic_maxima_and_times():
    s = vc_local_summary(sine_squared_histories(), D0_MM, "vcmax_ais4_two_point_logistic")
    d0 = D0_MM * 1e-3
    vel_max = math.pi * D_MAX_M / PERIOD_S
    vc_max = 3 * math.sqrt(3) / 8 * math.pi * D_MAX_M**2 / (PERIOD_S * d0)
    dt_us = DT_S * 1e6
    # central differences: relative error ~ (2 pi dt/T)^2 / 6 ~ 1e-5; tolerance 1e-4
    assert s["d0_mm"] == D0_MM
    assert s["max_compression_mm"] == pytest.approx(D_MAX_M * 1e3, rel=1e-9)
    assert s["max_compression_ratio_pct"] == pytest.approx(100 * D_MAX_M / d0, rel=1e-9)
    assert s["max_compression_velocity_m_s"] == pytest.approx(vel_max, rel=1e-4)
    assert s["vc_max_m_s"] == pytest.approx(vc_max, rel=1e-4)
    # times within one output interval
    assert s["time_of_max_velocity_us"] == pytest.approx(PERIOD_S * 1e6 / 4, abs=dt_us)
    assert s["time_of_vc_max_us"] == pytest.approx(PERIOD_S * 1e6 / 3, abs=dt_us)
    assert s["time_of_max_compression_us"] == pytest.approx(PERIOD_S * 1e6 / 2, abs=dt_us)


def test_vc_history_matches_the_analytic_curve():
    h = sine_squared_histories()
    t = h.t_s
    w = np.pi / PERIOD_S
    d = D_MAX_M * np.sin(w * t) ** 2
    vc_exact = D_MAX_M * w * np.sin(2 * w * t) * d / (D0_MM * 1e-3)
    vc = vc_local_history(h, D0_MM)
    assert vc.shape == t.shape
    # interior points (the two ends use one-sided differences)
    assert np.max(np.abs(vc[1:-1] - vc_exact[1:-1])) < 1e-4 * np.max(vc_exact)


def test_vc_history_needs_a_positive_d0():
    with pytest.raises(ValueError):
        vc_local_history(sine_squared_histories(), 0.0)


def test_without_d0_only_the_compression_is_given():
    s = vc_local_summary(sine_squared_histories(), None, "vcmax_ais4_two_point_logistic")
    assert s["max_compression_mm"] == pytest.approx(1.22, rel=1e-9)
    assert s["vc_max_m_s"] is None and s["max_compression_ratio_pct"] is None
    assert s["risk"]["p_ais4_plus"] is None
    assert all(th["exceeded"] is None for th in s["risk"]["thresholds"])


def test_no_muscle_channels_gives_none():
    h = Histories(0.0, DT_S, {"bfd": np.zeros(10)})
    assert vc_local_summary(h, D0_MM, "vcmax_ais4_two_point_logistic") is None


def test_a_cfc_filter_removes_ringing_and_keeps_a_slow_compression():
    """D(t) = D_max sin^2(pi (t - T)/T) on [T, 2T] (T = 20 ms: its content lies under 100 Hz,
    inside CFC 180's pass band), plus a 20 kHz ringing of 5 % of D_max. Unfiltered, VC is the
    ringing's (its rate 2 pi f A is 40 times the pulse's); with D_local at CFC 180 the ringing
    goes and VC_max comes back to the pulse's closed form within 1 %, at T + T/3."""
    period, dt = 20e-3, 10e-6
    t = np.arange(0.0, 3 * period, dt)
    pulse = np.where(
        (t >= period) & (t <= 2 * period), D_MAX_M * np.sin(np.pi * (t - period) / period) ** 2, 0.0
    )
    ring = 0.05 * D_MAX_M * np.sin(2 * np.pi * 20e3 * t)
    hist = Histories(0.0, dt, {"muscle.outer.disp": pulse + ring, "muscle.inner.disp": 0 * t})
    d0 = D0_MM * 1e-3
    vc_max = 3 * math.sqrt(3) / 8 * math.pi * D_MAX_M**2 / (period * d0)
    raw = vc_local_summary(hist, D0_MM, "vcmax_ais4_two_point_logistic")
    cfc = vc_local_summary(hist, D0_MM, "vcmax_ais4_two_point_logistic", filter_cfc=180)
    assert raw["d_local_filter_cfc"] is None and cfc["d_local_filter_cfc"] == 180
    assert raw["vc_max_m_s"] > 10 * vc_max
    assert cfc["vc_max_m_s"] == pytest.approx(vc_max, rel=0.01)
    assert cfc["time_of_vc_max_us"] == pytest.approx(1e6 * (period + period / 3), rel=0.01)
    assert cfc["max_compression_mm"] == pytest.approx(1e3 * D_MAX_M, rel=0.01)
    # the channel is the same filtered VC
    assert vc_local_history(hist, D0_MM, 180).max() == pytest.approx(cfc["vc_max_m_s"], rel=1e-12)
