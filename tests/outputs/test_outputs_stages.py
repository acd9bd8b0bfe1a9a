"""Stage windows: defaults on our clock, user overrides, half-open membership."""

import numpy as np
import pytest

from solver.outputs import DEFAULT_STAGE_WINDOWS_US, stage_windows_us
from solver.outputs.stages import sample_times_us, stages_summary, window_mask


def test_default_windows_are_the_papers_less_8_us():
    w = stage_windows_us(1592.0)
    assert w == {"I": (0.0, 8.0), "II": (8.0, 31.0), "III": (31.0, 72.0), "IV": (72.0, 1592.0)}
    assert stages_summary(w)["III"] == {"start_us": 31.0, "end_us": 72.0}
    assert DEFAULT_STAGE_WINDOWS_US["IV"][1] is None


def test_user_windows_replace_by_name():
    w = stage_windows_us(500.0, {"III": (30.0, 70.0), "IV": (70.0, float("inf"))})
    assert w["III"] == (30.0, 70.0) and w["IV"] == (70.0, 500.0) and w["I"] == (0.0, 8.0)


def test_invalid_user_window_raises():
    with pytest.raises(ValueError):
        stage_windows_us(500.0, {"III": (40.0, 40.0)})


def test_windows_are_half_open_on_exact_sample_times():
    # 0.1 us sampling: 8.0 us and 72.0 us must land exactly on the boundaries
    t_us = sample_times_us(0.0, 1e-7, 2000)
    w = stage_windows_us(float(t_us[-1]))
    at_8 = int(np.flatnonzero(t_us == 8.0)[0])
    assert not window_mask(t_us, w["I"])[at_8] and window_mask(t_us, w["II"])[at_8]
    counts = [int(window_mask(t_us, w[s]).sum()) for s in ("I", "II", "III")]
    assert counts == [80, 230, 410]


def test_a_short_run_gets_an_empty_stage_iv():
    w = stage_windows_us(50.0)
    assert w["IV"] == (72.0, 72.0)
