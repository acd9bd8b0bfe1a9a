"""LS-DYNA nodout and elout ASCII blocks, and binout through lasso-python."""

from __future__ import annotations

import numpy as np
import pytest

from solver.validation import (
    MeasurementError,
    read_binout,
    read_elout,
    read_measurement,
    read_nodout,
)

TIMES = [0.0, 1e-3, 2e-3, 3e-3]  # ms in the mm-ms-kg system
NODES = [1001, 1002]


def _disp():
    return [{1001: (0.0, 0.0, -2.0 * k), 1002: (0.1 * k, 0.0, 0.0)} for k in range(len(TIMES))]


def test_nodout_units_sign_and_detection(tmp_path, lsdyna_writers):
    path = lsdyna_writers["nodout"](tmp_path / "nodout", TIMES, NODES, _disp())
    mapping = {
        "units": "mm-ms-kg",
        "1001:z_disp": {"channel": "bfd", "scale": -1},
        "nodout:1002:x_disp": "sternum.disp",
    }
    cs = read_nodout(path, mapping)
    np.testing.assert_allclose(cs["bfd"].time_s, np.array(TIMES) * 1e-3)
    np.testing.assert_allclose(cs["bfd"].values, 2e-3 * np.arange(4))  # mm -> m, sign flipped
    np.testing.assert_allclose(cs["sternum.disp"].values, 1e-4 * np.arange(4))
    auto = read_measurement(path.read_bytes(), mapping=mapping, name="nodout")
    assert auto.format == "lsdyna-nodout" and auto.names == ["bfd", "sternum.disp"]


def test_nodout_errors(tmp_path, lsdyna_writers):
    path = lsdyna_writers["nodout"](tmp_path / "nodout", TIMES, NODES, _disp())
    with pytest.raises(MeasurementError, match="quantities of 1001") as info:
        read_nodout(path, {"1001:w_disp": "bfd"})
    assert info.value.field == "mapping['1001:w_disp']"
    with pytest.raises(MeasurementError, match="m, but 'right_lung.pressure' is in Pa"):
        read_nodout(path, {"1001:z_disp": "right_lung.pressure"})
    with pytest.raises(MeasurementError, match="unit system"):
        read_nodout(path, {"units": "furlong", "1001:z_disp": "bfd"})
    with pytest.raises(MeasurementError, match="mapping is needed"):
        read_nodout(path, None)
    lines = path.read_text().splitlines()
    bad = next(i for i, s in enumerate(lines) if "x-disp" in s) + 2  # node 1002's row
    lines[bad] = lines[bad][:40]  # a truncated row
    path.write_text("\n".join(lines))
    with pytest.raises(MeasurementError) as info:
        read_nodout(path, {"1001:z_disp": "bfd"})
    assert info.value.line == bad + 1 and info.value.field == "nodal point"
    assert "nodout" in str(info.value) and f"line {bad + 1}" in str(info.value)


def _stress():
    return [
        {7: (1.0 * k, 0.0, 0.0, 0.0, 0.0, 0.0), 8: (k, k, k, 0.5 * k, 0.0, 0.0)}
        for k in range(len(TIMES))
    ]


def test_elout_von_mises_and_components(tmp_path, lsdyna_writers):
    path = lsdyna_writers["elout"](tmp_path / "elout", TIMES, [7, 8], _stress())
    cs = read_elout(
        path,
        {
            "units": "mm-ms-kg",
            "7:von_mises": "rib.stress",
            "8:von_mises": "heart.stress",
            "8:sig_xy": "heart.pressure",
        },
    )
    # uniaxial: von Mises = |sxx|; hydrostatic + shear: sqrt(3) |sxy|; GPa -> Pa
    np.testing.assert_allclose(cs["rib.stress"].values, 1e9 * np.arange(4), rtol=1e-4)
    np.testing.assert_allclose(
        cs["heart.stress"].values, 1e9 * np.sqrt(3) * 0.5 * np.arange(4), rtol=1e-4
    )
    np.testing.assert_allclose(cs["heart.pressure"].values, 0.5e9 * np.arange(4), rtol=1e-4)
    assert read_measurement(path, mapping={"7:von_mises": "rib.stress"}).format == "lsdyna-elout"


def test_elout_errors(tmp_path, lsdyna_writers):
    path = lsdyna_writers["elout"](tmp_path / "elout", TIMES, [7, 8], _stress())
    with pytest.raises(MeasurementError, match="no id 9"):
        read_elout(path, {"9:von_mises": "rib.stress"})
    lines = path.read_text().splitlines()
    bad = next(i for i, s in enumerate(lines) if "elastic" in s)
    lines[bad] = lines[bad][:45]
    path.write_text("\n".join(lines))
    with pytest.raises(MeasurementError) as info:
        read_elout(path, {"7:von_mises": "rib.stress"})
    assert info.value.line == bad + 1 and "sig-xx" in info.value.field
    with pytest.raises(MeasurementError, match="e l e m e n t"):
        read_elout(b"nothing here\n", {"7:von_mises": "rib.stress"}, name="elout")


def test_binout_through_lasso(tmp_path, lsdyna_writers):
    z = [[-2.0 * k, 0.5 * k] for k in range(len(TIMES))]
    path = lsdyna_writers["binout"](tmp_path / "binout", TIMES, NODES, z)
    mapping = {
        "units": "mm-ms-kg",
        "nodout:1001:z_disp": {"channel": "bfd", "scale": -1},
        "nodout:1002:z_disp": "sternum.disp",
    }
    cs = read_binout(path, mapping)
    np.testing.assert_allclose(cs["bfd"].time_s, np.array(TIMES) * 1e-3)
    np.testing.assert_allclose(cs["bfd"].values, 2e-3 * np.arange(4))
    np.testing.assert_allclose(cs["sternum.disp"].values, 0.5e-3 * np.arange(4))
    auto = read_measurement(path.read_bytes(), mapping=mapping, name="binout")
    assert auto.format == "lsdyna-binout"


def test_binout_errors(tmp_path, lsdyna_writers):
    with pytest.raises(MeasurementError, match="not a readable binout"):
        read_binout(b"\x00\x01garbage" * 10, {"nodout:1:z_disp": "bfd"}, name="binout")
    z = [[0.0, 0.0] for _ in TIMES]
    path = lsdyna_writers["binout"](tmp_path / "binout", TIMES, NODES, z)
    with pytest.raises(MeasurementError, match="has no elout"):
        read_binout(path, {"elout:1:von_mises": "rib.stress"})
    with pytest.raises(MeasurementError, match="binout keys"):
        read_binout(path, {"1001:z_disp": "bfd"})
    with pytest.raises(MeasurementError, match="nodout/y_displacement"):
        read_binout(path, {"nodout:1001:y_disp": "bfd"})
