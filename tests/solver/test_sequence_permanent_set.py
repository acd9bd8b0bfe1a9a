"""The dent a shot leaves for the next (``solver.sequence.unloaded_meridian_w``), on analytic cases.

The permanent set is the laminate's stress-free meridian: each segment keeps its reference radial
extent and takes its reference length lengthened by its meridional draw-in slip.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from solver.kernels import plate as pk
from solver.plate_mesh import init_segment_state
from solver.sequence import unloaded_meridian_w

N = 20
DR = 2.5e-3


def meridian(w: np.ndarray | None = None) -> np.ndarray:
    r = np.arange(N + 1) * DR
    x = np.zeros((N + 1, 2))
    x[:, 0] = r
    if w is not None:
        x[:, 1] = w
    return x


def state(x: np.ndarray, slip: np.ndarray | float = 0.0) -> np.ndarray:
    s = init_segment_state(x[:, 0], x, 10.0)
    s[:, pk.S_SLIP_S] = slip
    return s


def test_no_slip_on_a_flat_insert_leaves_no_dent():
    x = meridian()
    assert np.array_equal(unloaded_meridian_w(x, state(x)), np.zeros(N + 1))


def test_uniform_slip_gives_a_cone_of_the_stretched_length():
    # every segment of length dr becomes dr (1 + s) long over the same dr: a cone of
    # slope sqrt((1 + s)^2 - 1) into the body, apex on the axis, edge where it was
    s = 0.01
    x = meridian()
    w = unloaded_meridian_w(x, state(x, s))
    slope = math.sqrt((1.0 + s) ** 2 - 1.0)
    expect = (N - np.arange(N + 1)) * DR * slope
    assert w == pytest.approx(expect, rel=1e-12, abs=1e-15)
    assert w[0] == pytest.approx(N * DR * math.sqrt(2 * s + s * s), rel=1e-12)


def test_a_dented_reference_without_slip_keeps_its_shape():
    # a later shot starts from the earlier dent; with no new slip the dent is what it was
    w0 = 6e-3 * np.cos(0.5 * math.pi * np.arange(N + 1) / N) ** 2
    x = meridian(w0)
    assert unloaded_meridian_w(x, state(x)) == pytest.approx(w0, rel=1e-9, abs=1e-15)


def test_slip_inside_a_radius_leaves_the_rest_flat():
    slip = np.zeros(N)
    slip[:4] = 0.02
    x = meridian()
    w = unloaded_meridian_w(x, state(x, slip))
    assert np.all(w[4:] == 0.0)
    assert w[0] == pytest.approx(4 * DR * math.sqrt(1.02**2 - 1.0), rel=1e-12)
    assert np.all(np.diff(w[:5]) < 0.0)  # deepest on the axis
