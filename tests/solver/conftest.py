"""Fixtures of the solver tests."""

from __future__ import annotations

import pytest
from solver_cases import paper_spec, run_cached


@pytest.fixture(scope="session")
def paper_result():
    return run_cached("paper_b1", paper_spec())
