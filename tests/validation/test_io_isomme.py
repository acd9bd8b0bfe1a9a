"""ISO-MME folders and zips: header keys, units to SI, CFC class, mapping, repeats, errors."""

from __future__ import annotations

import numpy as np
import pytest

from solver.validation import MeasurementError, read_isomme, read_measurement
from solver.validation.io.units import STANDARD_GRAVITY_M_S2


def _channels(n=50):
    t = np.arange(n)
    return [
        {
            "code": "11CHST0000THDSXP",
            "name": "Chest deflection",
            "unit": "mm",
            "t0": -1e-5,
            "dt": 1e-6,
            "values": 0.5 * t,
            "cfc": 600,
        },
        {
            "code": "11STRN0000THACXP",
            "name": "Sternum accel X",
            "unit": "g",
            "t0": -1e-5,
            "dt": 1e-6,
            "values": np.sin(t / 5.0),
        },
        {
            "code": "11LUNGRI00THPRXP",
            "name": "Lung pressure",
            "unit": "kPa",
            "t0": 0.0,
            "dt": 2e-6,
            "values": 1.0 + 0 * t,
        },
    ]


MAPPING = {"11CHST0000THDSXP": "bfd", "Sternum accel X": {"channel": "sternum.accel", "scale": -1}}


def test_folder_and_zip(tmp_path, isomme_writer, zipper):
    folder = isomme_writer(tmp_path / "T0042", _channels())
    for source in (folder, zipper(folder, tmp_path / "T0042.zip")):
        cs = read_isomme(source, MAPPING)
        assert cs.names == ["bfd", "sternum.accel"]  # the unmapped lung channel is skipped
        bfd = cs["bfd"]
        assert bfd.unit == "m" and bfd.cfc == 600.0
        np.testing.assert_allclose(bfd.time_s[:3], [-1e-5, -9e-6, -8e-6])
        np.testing.assert_allclose(bfd.values[4], 2e-3)
        acc = cs["sternum.accel"]  # mapped by channel name, sign flipped, g -> m/s^2
        np.testing.assert_allclose(acc.values[10], -np.sin(2.0) * STANDARD_GRAVITY_M_S2, rtol=1e-6)
    zipped = (tmp_path / "T0042.zip").read_bytes()
    assert read_measurement(zipped, mapping=MAPPING, name="up.zip").format == "iso-mme"


def test_repeats_by_mapping(tmp_path, isomme_writer):
    chans = _channels()
    chans[1] = dict(chans[0], code="11CHST0000THDSXQ", values=chans[0]["values"] + 1.0)
    folder = isomme_writer(tmp_path / "T1", chans)
    cs = read_isomme(folder, {"11CHST0000THDSXP": "bfd#1", "11CHST0000THDSXQ": "bfd#2"})
    assert cs["bfd"].n_repeats == 2
    np.testing.assert_allclose(cs["bfd"].values[0], 0.5e-3)
    np.testing.assert_allclose(cs["bfd"].spread[0], np.std([0.0, 1e-3], ddof=1))


def _break(folder, number, old, new):
    path = folder / "Channel" / f"T0042.{number:03d}"
    path.write_text(path.read_text().replace(old, new, 1))
    return path


@pytest.mark.parametrize(
    "old,new,field,line",
    [
        ("Unit                        :mm", "Unit                        :furlong", "Unit", 5),
        (
            "Sampling interval           :1.000000E-06",
            "Sampling interval           :-1",
            "Sampling interval",
            7,
        ),
        (
            "Time of first sample        :-1.000000E-05",
            "Time of first sample        :soon",
            "Time of first sample",
            8,
        ),
        (
            "Number of samples           :50",
            "Number of samples           :51",
            "Number of samples",
            9,
        ),
        ("2.000000E+00\n", "2.0O0000E+00\n", "data", 15),
        ("Unit                        :mm", "Unit                        :kPa", "Unit", 5),
    ],
)
def test_broken_channel_file_names_file_line_field(tmp_path, isomme_writer, old, new, field, line):
    folder = isomme_writer(tmp_path / "T0042", _channels())
    _break(folder, 1, old, new)
    with pytest.raises(MeasurementError) as info:
        read_isomme(folder, MAPPING)
    err = info.value
    assert "Channel/T0042.001" in err.file and err.field == field and err.line == line
    assert f"line {line}" in str(err) and field in str(err)


def test_missing_header_key_and_mapping_errors(tmp_path, isomme_writer, zipper):
    folder = isomme_writer(tmp_path / "T0042", _channels())
    with pytest.raises(MeasurementError, match="no channel with code or name 'NOPE'") as info:
        read_isomme(folder, {"NOPE": "bfd"})
    assert info.value.field == "mapping['NOPE']"
    with pytest.raises(MeasurementError, match="give a mapping"):
        read_isomme(folder, None)
    with pytest.raises(MeasurementError, match="not a channel name"):
        read_isomme(folder, {"11CHST0000THDSXP": "bad name!"})
    _break(folder, 1, "Unit                        :mm", "Unit                        :NOVALUE")
    with pytest.raises(MeasurementError, match="missing") as info:
        read_isomme(zipper(folder, tmp_path / "b.zip"), MAPPING)
    assert info.value.field == "Unit" and "b.zip:T0042/Channel/T0042.001" in info.value.file


def test_chn_listing_must_match_files(tmp_path, isomme_writer):
    folder = isomme_writer(tmp_path / "T0042", _channels())
    (folder / "Channel" / "T0042.003").unlink()
    with pytest.raises(MeasurementError, match="listed but its file is missing") as info:
        read_isomme(folder, MAPPING)
    assert info.value.line == 5 and info.value.file.endswith("T0042.chn")


def test_not_a_zip_and_no_header(tmp_path, isomme_writer, zipper):
    with pytest.raises(MeasurementError, match="not a zip"):
        read_isomme(b"hello", MAPPING, name="x.zip")
    folder = isomme_writer(tmp_path / "T0042", _channels())
    (folder / "T0042.mme").unlink()
    with pytest.raises(MeasurementError, match=r"\.mme"):
        read_isomme(zipper(folder, tmp_path / "c.zip"), MAPPING)
