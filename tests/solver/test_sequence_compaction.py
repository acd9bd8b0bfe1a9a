"""The compaction effect on the paper's five-shot example.

The mechanism is what is tested: compaction acts only through earlier hits (shot 1 is the
baseline), its permanent set recesses the body's surface under earlier impact points and takes
load off the right-lung sensor, its stiffening alone makes tissue transmit more. The trend its
calibrated defaults give (tools/calibrate_compaction.py) is in solver/data/compaction_defaults.json.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from solver import parse_spec, simulate

pytestmark = pytest.mark.slow  # the five-shot group solved three ways

SEQUENCE = Path(__file__).resolve().parents[2] / "examples" / "paper_b1_five_shots.json"


def _maxima(effects):
    spec = json.loads(SEQUENCE.read_text())
    spec["solver"]["t_end_us"] = 600
    spec["effects"] = effects
    return np.array(simulate(parse_spec(spec)).summary["group"]["right_lung_max_pa"])


@pytest.fixture(scope="module")
def runs():
    return {
        "none": _maxima([]),
        "defaults": _maxima([{"name": "compaction"}]),
        "set_only": _maxima(
            [{"name": "compaction", "params": {"stiffening": 0.0, "permanent_set": 0.05}}]
        ),
        "stiff_only": _maxima(
            [{"name": "compaction", "params": {"stiffening": 0.5, "permanent_set": 0.0}}]
        ),
    }


def test_the_first_shot_meets_fresh_tissue(runs):
    for name in ("defaults", "set_only", "stiff_only"):
        assert runs[name][0] == runs["none"][0]


def test_permanent_set_takes_load_off_the_later_shots(runs):
    assert np.all(runs["set_only"][1:] < runs["none"][1:])


def test_stiffening_alone_transmits_more(runs):
    assert np.all(runs["stiff_only"][1:] > runs["none"][1:])


def test_named_compaction_changes_every_later_shot(runs):
    assert np.all(runs["defaults"][1:] != runs["none"][1:])
