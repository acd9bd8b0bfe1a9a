"""The VClocal reading (PHYSICS.md 4): node-set disc means, the sampled rate, compressing samples.

Known answers: the disc mean of u(r) = r over r <= R is 2R/3, exact for the linear interpolant
the weights integrate; of a uniform u, u. On D(t) = D_max sin^2(pi t/T) sampled every h, the
central difference gives dD/dt = (pi D_max/T) sin(2 pi t/T) sinc-scaled by sin(2 pi h/T)/(2 pi h/T).
"""

import math

import numpy as np
import pytest

from solver.outputs.vc_local import CompressionSamples, compression_summary, contract_samples
from solver.tissue_mesh import structured_mesh
from solver.vc_sampling import sampling_grid, surface_node_set

D_MAX_M = 1.22e-3
D0_MM = 33.71
PERIOD_S = 200e-6


def _row(n_r: int, width_m: float = 0.03):
    x0, _conn = structured_mesh(np.linspace(0.0, width_m, n_r + 1), np.array([0.0, 1e-3, 2e-3]))
    return x0


@pytest.mark.parametrize("radius_m", [0.01, 0.0137, 0.03])
def test_disc_mean_of_a_field_linear_in_r_is_exact(radius_m):
    x0 = _row(12)
    nodes, w = surface_node_set(x0, 0.0, radius_m)
    assert w.sum() == pytest.approx(1.0, rel=1e-14)
    assert np.all(np.abs(x0[nodes, 1]) < 1e-12)  # the row asked for
    assert float(w @ x0[nodes, 0]) == pytest.approx(2.0 * radius_m / 3.0, rel=1e-12)
    assert float(w @ np.full(nodes.size, 3.5e-3)) == pytest.approx(3.5e-3, rel=1e-14)


def test_disc_mean_of_a_quadratic_field_converges_at_second_order():
    radius = 0.01
    errors = []
    for n in (6, 12, 24):
        x0 = _row(n)
        nodes, w = surface_node_set(x0, 0.0, radius)
        errors.append(abs(float(w @ x0[nodes, 0] ** 2) - radius**2 / 2.0))
    assert errors[0] / errors[1] == pytest.approx(4.0, rel=0.15)
    assert errors[1] / errors[2] == pytest.approx(4.0, rel=0.15)


def test_zero_radius_is_the_axis_node_alone():
    x0 = _row(8)
    nodes, w = surface_node_set(x0, 2e-3, 0.0)
    assert w.tolist() == [1.0]
    assert x0[nodes[0], 0] == 0.0 and x0[nodes[0], 1] == pytest.approx(2e-3)


def test_sampled_rate_and_vc_match_the_sampled_closed_form():
    h = 10e-6
    t = 2e-6 + h * np.arange(int((PERIOD_S - 2e-6) / h) + 1)
    d = D_MAX_M * np.sin(np.pi * t / PERIOD_S) ** 2
    s = compression_summary(t, d, D0_MM)
    # central difference of sin(2 pi t / T): amplitude scaled by sin(w h)/(w h), w = 2 pi / T
    wh = 2.0 * math.pi * h / PERIOD_S
    rate = (math.pi * D_MAX_M / PERIOD_S) * np.sin(2 * np.pi * t / PERIOD_S) * math.sin(wh) / wh
    inner = slice(1, -1)
    assert s["max_compression_velocity_m_s"] == pytest.approx(rate[inner].max(), rel=1e-9)
    vc = rate * d / (D0_MM * 1e-3)
    assert s["vc_max_m_s"] == pytest.approx(vc[inner].max(), rel=1e-9)
    assert s["time_of_vc_max_us"] == pytest.approx(1e6 * t[inner][np.argmax(vc[inner])], abs=1e-6)
    assert s["max_compression_mm"] == pytest.approx(1e3 * d.max(), rel=1e-12)


def test_a_stretching_layer_does_not_count_as_compression():
    t = 1e-5 * np.arange(21)
    d = -D_MAX_M * np.sin(np.pi * t / t[-1]) ** 2  # extension: V C > 0 where both are negative
    rate = np.gradient(d, t)
    assert np.max(rate * d) > 0.0
    s = compression_summary(t, d, D0_MM)
    assert s["vc_max_m_s"] == 0.0
    assert s["time_of_vc_max_us"] is None


def test_a_filtered_reading_filters_the_fine_samples_then_takes_the_grid():
    reading = {"region_radius_mm": 10.0, "sample_us": 10.0, "sample_phase_us": 2.0,
               "filter_cfc": 600}  # fmt: skip
    period = 4e-3  # a 250 Hz compression: a CFC 600 filter (1 kHz) passes it
    interval, phase, rows = sampling_grid(reading, period, 1e-6)
    assert (interval, phase, rows) == (1e-6, 0.0, 4001)
    t = interval * np.arange(rows)
    d = D_MAX_M * np.sin(np.pi * t / period) ** 2
    grid, dk = contract_samples(CompressionSamples(t, d, reading))
    # within 1 % of the peak: the filter's start-up from its odd padding is the error
    np.testing.assert_allclose(grid, 2e-6 + 1e-5 * np.arange(400), rtol=0, atol=1e-15)
    np.testing.assert_allclose(
        dk, D_MAX_M * np.sin(np.pi * grid / period) ** 2, atol=1e-2 * D_MAX_M
    )


def test_unfiltered_grid_starts_at_the_phase():
    reading = {"region_radius_mm": 10.0, "sample_us": 10.0, "sample_phase_us": 2.0,
               "filter_cfc": None}  # fmt: skip
    interval, phase, rows = sampling_grid(reading, 1600e-6, 1e-6)
    assert (interval, phase, rows) == (pytest.approx(1e-5, rel=1e-15), 2e-6, 160)
