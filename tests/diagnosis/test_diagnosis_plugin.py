"""The example plugin end to end at the solver level: installed with pip, listed by the
catalog, used in a spec (its version in the result's provenance), found by the diagnosis."""

from __future__ import annotations

import importlib
import site
import subprocess
import sys
import sysconfig
from pathlib import Path

import numpy as np
import pytest
from diagnosis_cases import TRUTH_MESH, paper_spec, solve

from solver import simulate
from solver.effect_declarations import plugins
from solver.effects import catalog
from solver.validation.diagnosis.diagnose import diagnose
from solver.validation.diagnosis.synthetic import synthetic_measurement

PLUGIN = Path(__file__).resolve().parents[2] / "examples" / "babt_example_plugin"
pytestmark = pytest.mark.slow


def _pip(*args: str) -> None:
    subprocess.run([sys.executable, "-m", "pip", "--quiet", *args], check=True)


@pytest.fixture(scope="module")
def plugin_installed():
    # no dependencies, and no build isolation when setuptools and wheel are installed (then
    # the test needs no network)
    try:
        _pip("install", "--no-deps", "--no-build-isolation", "-e", str(PLUGIN))
    except subprocess.CalledProcessError:
        _pip("install", "--no-deps", "-e", str(PLUGIN))
    site.addsitedir(sysconfig.get_paths()["purelib"])  # this process reads the new .pth
    importlib.invalidate_caches()
    plugins.cache_clear()
    yield
    _pip("uninstall", "--yes", "babt-example-plugin")
    plugins.cache_clear()


def test_plugin_is_listed_used_and_found(plugin_installed):
    effects = catalog()
    assert "dic_scale" in effects
    assert effects["dic_scale"].version == "0.1.0"
    assert len(effects) >= 12  # the eleven built-in ones and the plugin

    base = simulate(paper_spec(effects=None, mesh_scale=2.0))
    scaled = simulate(paper_spec(effects=[("dic_scale", {"scale": 1.1})], mesh_scale=2.0))
    assert {"name": "dic_scale", "params": {"scale": 1.1}, "version": "0.1.0"} in scaled.summary[
        "provenance"
    ]["effects"]
    assert np.allclose(scaled.histories[0].channels["bfd"], 1.1 * base.histories[0].channels["bfd"])

    truth = solve(paper_spec(TRUTH_MESH, [("dic_scale", {"scale": 0.9})]))
    report = diagnose(paper_spec(), synthetic_measurement(truth, seed=5), solve=solve)
    assert report["significant"], report["verdict"]
    top = report["ranking"][0]
    assert top["effect"] == "dic_scale" or (report["tie"] and "dic_scale" in report["tie"])
    item = next(e for e in report["ranking"] if e["effect"] == "dic_scale")
    lo, hi = item["param_intervals"]["scale"]
    assert lo <= 0.9 <= hi
    assert item["version"] == "0.1.0"
