"""Measurement CSV (FORMATS.md): reading with comments, cfc, sigma, repeats, missing cells;
errors naming file, line and column, the first in the reader's order; line breaks, BOM and
ISO-8859-1; the same answers from bytes and from a file, whatever the block size; memory;
limits; round trip with the histories writer."""

from __future__ import annotations

import io
import tracemalloc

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
from solver.validation.io import io_csv
from solver.validation.io.units import STANDARD_GRAVITY_M_S2, accepted_units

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


# --- the one reader: line breaks, encodings, the order of errors, block sizes ----------------

MM = 1e-3
READS = {  # text: {channel: (unit, time_s, repeats (one curve when single), cfc, sigma)}
    "plain": (
        "time_s,bfd [mm]\n0,1\n1e-6,2\n2e-6,3\n",
        {"bfd": ("m", [0, 1e-6, 2e-6], [[1 * MM, 2 * MM, 3 * MM]], None, None)},
    ),
    "repeats, directives, missing cells": (
        "# a comment\n# cfc bfd 1000\n# sigma bfd 0.05\n"
        "time_s,bfd#1 [mm],bfd#2 [mm],plate.back_velocity [mm/ms]\n"
        "0,1,,5\n\n1e-6, 2 ,2.5,6\n2e-6,3,3.5,\n3e-6,4,4.5,8\n",
        {
            "bfd": (
                "m",
                [0, 1e-6, 2e-6, 3e-6],
                [[1 * MM, 2 * MM, 3 * MM, 4 * MM], [np.nan, 2.5 * MM, 3.5 * MM, 4.5 * MM]],
                1000.0,
                0.05 * MM,
            ),
            "plate.back_velocity": ("m/s", [0, 1e-6, 2e-6, 3e-6], [[5, 6, np.nan, 8]], None, None),
        },
    ),
    "BOM and CRLF": (
        "\ufefftime_s,bfd [mm]\r\n0,1\r\n1e-6,2\r\n",
        {"bfd": ("m", [0, 1e-6], [[1 * MM, 2 * MM]], None, None)},
    ),
    "CR only and a form feed": (
        "time_s,bfd [cm]\r0,1\r1e-6,2\x0c2e-6,3\r",
        {"bfd": ("m", [0, 1e-6, 2e-6], [[0.01, 0.02, 0.03]], None, None)},
    ),
    "no final newline, ms": (
        "time_s,bfd [m]\n0,0.001\n1e-3,0.002",
        {"bfd": ("m", [0, 1e-3], [[1 * MM, 2 * MM]], None, None)},
    ),
}
FAILS = {  # text: (message, line, field); of several errors, the first in the reader's order
    "no header": (
        "# only a comment\n\n",
        ("no header line (expected 'time_s,<channel> [<unit>],...')", None, None),
    ),
    "bad directive after a bad header": (
        "time_s,bfd [furlong]\n0,1\n# cfc bfd\n",
        ("'# cfc' takes a channel and a number, got 'bfd'", 3, "cfc"),
    ),
    "bad header": (
        "time_s,bfd [furlong]\n0,1\n1,2\n",
        (
            f"unit 'furlong' is not accepted (accepted: {', '.join(accepted_units())})",
            1,
            "column 2 (bfd [furlong])",
        ),
    ),
    "first column": (
        "t,bfd [mm]\n0,1\n1,2\n",
        ("first column must be 'time_s', got 't'", 1, "column 1"),
    ),
    "one row and a bad cell": (
        "time_s,bfd [mm]\n0,x\n",
        ("1 data rows; at least 2 are needed", None, None),
    ),
    "cell count": (
        "time_s,bfd [mm]\n0,1\n1e-6,2,3\n2e-6,x\n",
        ("3 cells, but the header (line 1) has 2 columns", 3, None),
    ),
    "time missing": (
        "time_s,bfd [mm]\n0,1\n,2\n",
        ("time is missing", 3, "column 1 (time_s)"),
    ),
    "not finite": (
        "time_s,bfd [mm]\n0,1\n1e-6,nan\n2e-6,oops\n",
        ("'nan' is not a finite number", 3, "column 2 (bfd [mm])"),
    ),
    "time does not increase": (
        "time_s,bfd [mm]\n0,1\n1e-6,2\n2e-6,3\n2e-6,4\n",
        (None, 5, "column 1 (time_s)"),  # the message: see test_time_that_does_not_increase
    ),
    "plain and repeat": (
        "time_s,bfd [mm],bfd#1 [mm]\n0,1,1\n1e-6,2,2\n",
        (
            "channel 'bfd' has a plain column and repeat columns; use 'bfd#1', ...",
            1,
            "bfd [mm]",
        ),
    ),
    "repeat twice": (
        "time_s,bfd#1 [mm],bfd#1 [m]\n0,1,1\n1e-6,2,2\n",
        ("column repeats column 2", 1, "column 3 (bfd#1 [m])"),
    ),
    "directive names no column": (
        "# cfc heart.disp 60\ntime_s,bfd [mm]\n0,1\n1e-6,2\n",
        ("'# cfc' names channel 'heart.disp', which has no column", 1, "cfc heart.disp"),
    ),
    "second cfc": (
        "# cfc bfd 60\n# CFC bfd 60\ntime_s,bfd [mm]\n0,1\n1e-6,2\n",
        ("second '# cfc' line", 2, "cfc bfd"),
    ),
    "bad sigma": (
        "# sigma bfd -1\ntime_s,bfd [mm]\n0,1\n1e-6,2\n",
        ("sigma '-1' must be a number >= 0", 1, "sigma bfd"),
    ),
    "no samples": (
        "time_s,bfd [mm]\n0,\n1e-6,\n",
        ("channel 'bfd' has no samples", None, "bfd [mm]"),
    ),
}
PAST_READ_AHEAD = b"# padding\n" * 4000  # the text reader decodes 8 kB at a time
LATIN1 = {  # not UTF-8 somewhere: the whole file is read as ISO-8859-1
    "good": (
        "time_s,bfd [mm]\n# caf\xe9\n0,1\n1e-6,2\n".encode("latin-1"),
        {"bfd": ("m", [0, 1e-6], [[1 * MM, 2 * MM]], None, None)},
    ),
    "an error before the byte that is not UTF-8": (
        "time_s,bfd [mm]\n0,1\n1e-6,\u00e9\n".encode() + PAST_READ_AHEAD + b"# \xe9\n",
        ("'\u00c3\u00a9' is not a finite number", 3, "column 2 (bfd [mm])"),
    ),
    "a bad directive before it": (
        "# cfc b\u00e9\ntime_s,bfd [mm]\n0,1\n1e-6,2\n".encode() + PAST_READ_AHEAD + b"\xff",
        ("'# cfc' takes a channel and a number, got 'b\u00c3\u00a9'", 1, "cfc"),
    ),
}
CASES = [pytest.param(t.encode(), want, id=k) for k, (t, want) in {**READS, **FAILS}.items()]
CASES += [pytest.param(b, want, id=f"latin-1: {k}") for k, (b, want) in LATIN1.items()]


def _read(data: bytes, how: str, tmp_path) -> object:
    """The reader's answer, a ChannelSet or the error, from bytes or from a file on disk."""
    try:
        if how == "bytes":
            return read_measurement_csv(data, name="m.csv")
        path = tmp_path / "spooled"
        path.write_bytes(data)
        with path.open("rb") as file:
            return io_csv.read_csv_stream(file, name="m.csv")
    except MeasurementError as exc:
        return exc


@pytest.mark.parametrize("how", ["bytes", "file"])
@pytest.mark.parametrize("block_values", [1, 5, io_csv.BLOCK_VALUES])
@pytest.mark.parametrize("data,want", CASES)
def test_each_case_reads_or_fails_as_written(data, want, how, block_values, tmp_path, monkeypatch):
    monkeypatch.setattr(io_csv, "BLOCK_VALUES", block_values)
    got = _read(data, how, tmp_path)
    if isinstance(want, tuple):
        assert isinstance(got, MeasurementError), got
        message, line, field = want
        assert (got.file, got.line, got.field) == ("m.csv", line, field)
        if message is not None:
            assert got.message == message
        return
    assert not isinstance(got, MeasurementError), got
    assert got.names == list(want) and got.source == "m.csv" and got.format == "csv"
    for name, (unit, time_s, curves, cfc, sigma) in want.items():
        chan = got[name]
        assert (chan.unit, chan.cfc, chan.source) == (unit, cfc, "m.csv")
        assert chan.sigma == (None if sigma is None else pytest.approx(sigma, rel=1e-12))
        np.testing.assert_allclose(chan.time_s, time_s, rtol=1e-15, atol=0)
        have = chan.repeats if len(curves) > 1 else [chan.values]
        assert len(have) == len(curves)
        for a, b in zip(have, curves, strict=True):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=0, equal_nan=True)


def test_time_that_does_not_increase():
    text = FAILS["time does not increase"][0]
    message = r"time 2e-06 s does not increase \(previous 2e-06 s\)"
    with pytest.raises(MeasurementError, match=message):
        read_measurement_csv(text.encode(), name="m.csv")


def test_a_large_csv_is_read_in_a_fraction_of_its_size():
    n = 30_000
    t = 1e-7 * np.arange(n)
    h = Histories(0.0, 1e-7, {f"gauge{k}.pressure": np.sin(t * 1e5) + k for k in range(3)})
    data = io_csv.histories_csv_text(h).encode()  # 1.9 MB
    tracemalloc.start()
    try:
        cs = read_measurement_csv(data, name="big.csv")
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert cs["gauge2.pressure"].values.size == n
    # beyond the bytes themselves: blocks of float64 rows and the channels (1.5 times the
    # file's size); a reader holding the text, its lines and their cells peaks near 10 times
    assert peak < 2 * len(data), f"{peak / 2**20:.1f} MiB for {len(data) / 2**20:.1f} MiB"
