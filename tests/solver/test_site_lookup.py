"""Look-ups on the body mesh: the vectorised ones give what the point-by-point ones give."""

from __future__ import annotations

import numpy as np
import pytest

from solver.site import Band, Layer, SiteGeometry
from solver.tissue_mesh import element_at, element_centroids, structured_mesh


def _geometry() -> SiteGeometry:
    inner = Band("inner", 0.0, 0.02, [Layer("muscle", 0.0, 0.01), Layer("lung", 0.01, 0.05)])
    outer = Band("outer", 0.02, 0.05, [Layer("muscle", 0.0, 0.02), Layer("heart", 0.02, 0.04)])
    return SiteGeometry(radius_m=0.05, depth_m=0.05, bands=[inner, outer])


def test_tissue_indices_match_tissue_at_point_by_point():
    geom = _geometry()
    names = ["muscle", "lung", "heart"]
    rng = np.random.default_rng(3)
    r = np.concatenate((rng.uniform(0.0, 0.06, 500), [0.0, 0.02, 0.05, 0.07]))
    z = np.concatenate((rng.uniform(-0.01, 0.06, 500), [0.01, 0.02, 0.04, 0.0]))
    expected = [names.index(geom.tissue_at(a, b)) for a, b in zip(r, z, strict=True)]
    got = geom.tissue_indices(r, z, names)
    assert got.dtype == np.int64
    np.testing.assert_array_equal(got, expected)
    assert set(expected) == {0, 1, 2}  # every branch of the rule is exercised


def test_tissue_indices_reject_a_point_outside_the_body():
    with pytest.raises(ValueError, match="outside the body"):
        _geometry().tissue_indices(np.array([0.01, -0.001]), np.array([0.0, 0.0]), ["muscle"])


def test_element_at_with_given_centroids_is_element_at():
    x0, conn = structured_mesh(np.linspace(0.0, 0.03, 7), np.linspace(0.0, 0.02, 5))
    x = x0 + 1e-4 * np.sin(300.0 * x0[:, ::-1])  # a deformed mesh
    cen = element_centroids(x, conn)
    rng = np.random.default_rng(5)
    for r, z in zip(rng.uniform(0.001, 0.029, 50), rng.uniform(0.001, 0.019, 50), strict=True):
        e = element_at(x, conn, r, z, cen)
        assert e == element_at(x, conn, r, z)
    # a shared node goes to the lowest-numbered element that holds it
    node = 2 * 7 + 3
    owners = np.flatnonzero((conn == node).any(axis=1))
    assert element_at(x, conn, x[node, 0], x[node, 1], cen) == owners.min()
