"""The body mesh's quality check (``tissue_mesh.tangled_elements``) and what a result says of it.

A bilinear quad is valid where its Jacobian is positive, and that holds over the element iff it
holds at the four corners. A concave (dart) element keeps a positive centroid area, which is
all the tissue kernel's inversion check sees, yet fails at one corner; a bow-tie fails too.
The paper's thorax stays valid; the filling block at its stored filling G tangles (measured:
docs/SOLVER.md), and its paper-table row does not pass whatever it reads.
"""

from __future__ import annotations

import numpy as np
from solver_cases import paper_spec

from solver import simulate
from solver.outputs.paper_compare import compare_with_paper
from solver.spec import parse_spec
from solver.tissue_mesh import element_areas, tangled_elements

CONN = np.array([[0, 1, 2, 3]])


def test_corner_jacobians_find_what_the_centroid_area_misses():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    dart = np.array([[0.0, 0.0], [2.0, 0.0], [0.3, 0.3], [0.0, 2.0]])  # concave at node 2
    bow_tie = square[[0, 1, 3, 2]]
    assert tangled_elements(square, CONN) == 0
    assert element_areas(dart, CONN)[0] > 0.0  # the one-point check passes it
    assert tangled_elements(dart, CONN) == 1
    assert tangled_elements(bow_tie, CONN) == 1
    two = np.vstack([square, dart + [5.0, 0.0]])
    assert tangled_elements(two, np.array([[0, 1, 2, 3], [4, 5, 6, 7]])) == 1
    assert tangled_elements(square, np.zeros((0, 4), dtype=np.int64)) == 0


def test_results_say_whether_the_body_mesh_stayed_valid():
    thorax = simulate(parse_spec(paper_spec(solver={"t_end_us": 300})))
    q = thorax.summary["mesh_quality"]
    assert q["valid"] and q["tangled_elements_max"] == 0 and q["tangled_first_seen_us"] is None
    block = simulate(parse_spec(paper_spec("paper_filling_block")))
    q = block.summary["mesh_quality"]
    assert not q["valid"] and q["tangled_elements_max"] > 0
    assert 0.0 < q["tangled_first_seen_us"] <= 1600.0
    free = simulate(parse_spec(paper_spec("paper_free_standing", solver={"t_end_us": 200})))
    assert free.summary["mesh_quality"] is None  # no body
    rows = compare_with_paper(thorax=None, free_standing=None, filling_block=block.summary)
    row = next(r for r in rows if r["quantity"] == "filling_indentation_mm")
    assert row["pass"] is False and "the body mesh tangled" in row["note"]
