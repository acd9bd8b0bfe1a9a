"""Measurement CSV (FORMATS.md): reading with comments, cfc, sigma, repeats, missing cells;
errors naming file, line and column; limits; round trip with the histories writer."""

from __future__ import annotations

import io

import numpy as np
import pytest

from solver.result import Histories
from solver.validation import (
    MAX_CHANNELS,
    MeasurementError,
    read_measurement,
    read_measurement_csv,
    write_histories_csv,
)
from solver.validation.io.units import STANDARD_GRAVITY_M_S2

GOOD = """# shot 3, lab X
# cfc bfd 1000
# sigma bfd 0.2
# sigma sternum.accel 1.5
time_s,bfd#1 [mm],bfd#2 [mm],bfd#3 [mm],right_lung.pressure [kPa],sternum.accel [g]
0.0,0.0,0.0,0.0,0.0,0.0
1e-6,1.0,2.0,3.0,10.0,1.0
2e-6,2.0,,4.0,20.0,
# a comment between rows
3e-6,3.0,4.0,5.0,,2.0
4e-6,4.0,5.0,6.0,40.0,3.0
"""


def test_reads_repeats_units_directives_and_missing_cells(tmp_path):
    path = tmp_path / "shot3.csv"
    path.write_text(GOOD)
    cs = read_measurement_csv(path)
    assert cs.names == ["bfd", "right_lung.pressure", "sternum.accel"]
    bfd = cs["bfd"]
    assert bfd.unit == "m" and bfd.n_repeats == 3 and bfd.cfc == 1000.0
    # mean of repeats (missing repeat 2 at row 3 is skipped), in metres
    np.testing.assert_allclose(bfd.values, [0.0, 2e-3, 3e-3, 4e-3, 5e-3], rtol=1e-12)
    np.testing.assert_allclose(bfd.spread[1], 1e-3, rtol=1e-12)  # s.d. of 1, 2, 3 mm
    assert bfd.sigma == pytest.approx(0.2e-3)  # sigma in the column's unit (mm) -> m
    lung = cs["right_lung.pressure"]
    assert lung.unit == "Pa" and np.isnan(lung.values[3]) and lung.values[4] == 40e3
    acc = cs["sternum.accel"]
    assert acc.values[4] == pytest.approx(3 * STANDARD_GRAVITY_M_S2)
    assert acc.sigma == pytest.approx(1.5 * STANDARD_GRAVITY_M_S2)
    assert acc.cfc is None and lung.sigma is None
    np.testing.assert_allclose(bfd.time_s, [0, 1e-6, 2e-6, 3e-6, 4e-6])
    assert read_measurement(path.read_bytes(), name="shot3.csv").names == cs.names


BROKEN = [
    # (text, expected line, expected fragment of the field)
    ("time_s,bfd [mm]\n0,1\n1e-6,abc\n", 3, "column 2 (bfd [mm])"),
    ("time_s,bfd [furlong]\n0,1\n1e-6,2\n", 1, "column 2 (bfd [furlong])"),
    ("time_s,bfd [Pa]\n0,1\n1e-6,2\n", 1, "column 2 (bfd [Pa])"),
    ("time_s,bfd\n0,1\n1e-6,2\n", 1, "column 2 (bfd)"),
    ("t,bfd [mm]\n0,1\n1e-6,2\n", 1, "column 1"),
    ("time_s,bfd [mm]\n0,1\n1e-6,2,3\n", 3, None),
    ("time_s,bfd [mm]\n0,1\n0,2\n", 3, "column 1 (time_s)"),
    ("time_s,bfd [mm]\n0,1\n,2\n", 3, "column 1 (time_s)"),
    ("# cfc bfd -5\ntime_s,bfd [mm]\n0,1\n1e-6,2\n", 1, "cfc bfd"),
    ("# sigma heart.pressure 3\ntime_s,bfd [mm]\n0,1\n1e-6,2\n", 1, "sigma heart.pressure"),
    ("time_s,bfd [mm],bfd [mm]\n0,1,1\n1e-6,2,2\n", 1, "column 3 (bfd [mm])"),
    ("time_s,bfd [mm],bfd#1 [mm]\n0,1,1\n1e-6,2,2\n", 1, "bfd [mm]"),
    ("time_s,bfd#0 [mm]\n0,1\n1e-6,2\n", 1, "column 2 (bfd#0 [mm])"),
    ("time_s,bfd [mm]\n0,inf\n1e-6,2\n", 2, "column 2 (bfd [mm])"),
]


@pytest.mark.parametrize("text,line,field", BROKEN)
def test_broken_files_name_file_line_and_column(text, line, field):
    with pytest.raises(MeasurementError) as info:
        read_measurement_csv(text.encode(), name="bad.csv")
    err = info.value
    assert err.file == "bad.csv" and "bad.csv" in str(err)
    assert err.line == line and f"line {line}" in str(err)
    if field is not None:
        assert field in err.field and field in str(err)


def test_too_few_rows_and_empty_channel():
    with pytest.raises(MeasurementError, match="at least 2"):
        read_measurement_csv(b"time_s,bfd [mm]\n0,1\n", name="x.csv")
    with pytest.raises(MeasurementError, match="no samples"):
        read_measurement_csv(b"time_s,bfd [mm]\n0,\n1e-6,\n", name="x.csv")


def test_channel_limit():
    names = [f"gauge{k}.pressure [Pa]" for k in range(MAX_CHANNELS + 1)]
    text = (
        "time_s,"
        + ",".join(names)
        + "\n"
        + "\n".join(",".join([str(t * 1e-6)] + ["1"] * len(names)) for t in range(3))
    )
    with pytest.raises(MeasurementError, match=f"limit is {MAX_CHANNELS}"):
        read_measurement_csv(text.encode(), name="many.csv")


def test_size_limit(monkeypatch):
    import solver.validation.io.inputs as inputs

    monkeypatch.setattr(inputs, "MAX_UPLOAD_BYTES", 100)
    with pytest.raises(MeasurementError, match="MiB"):
        read_measurement_csv(b"time_s,bfd [mm]\n" + b"0,1\n" * 60, name="big.csv")


def test_round_trip_with_the_writer(tmp_path):
    t0, dt, n = 0.0, 1e-7, 500
    t = t0 + dt * np.arange(n)
    h = Histories(
        t0,
        dt,
        {
            "bfd": 0.03 * np.sin(2e4 * t),
            "right_lung.pressure": 1.5e5 * np.exp(-t / 2e-5),
            "sternum.accel": -1.87e4 * t / t[-1],
        },
    )
    h.channels["bfd"][7] = np.nan  # a missing sample is written as an empty cell
    path = tmp_path / "h.csv"
    write_histories_csv(h, path)
    text = path.read_text()
    assert text.splitlines()[0] == ("time_s,bfd [m],right_lung.pressure [Pa],sternum.accel [m/s^2]")
    assert ",," in text.splitlines()[8] or text.splitlines()[8].split(",")[1] == ""
    back = read_measurement_csv(path)
    assert back.names == list(h.channels)
    np.testing.assert_allclose(back["bfd"].time_s, h.t_s, rtol=1e-9, atol=0)
    for name, values in h.channels.items():
        np.testing.assert_allclose(back[name].values, values, rtol=1e-9, equal_nan=True)
        assert back[name].unit == h.units[name]
    buf = io.StringIO()
    write_histories_csv(h, buf, channels=["bfd"])
    assert buf.getvalue().splitlines()[0] == "time_s,bfd [m]"
