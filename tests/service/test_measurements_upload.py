"""POST/GET /v1/measurements in-process: every upload format (fixtures written here, small),
JSON channels, broken files giving 422 that names file, line and field with nothing stored, the
50 MiB and channel-count limits, and tenant isolation. SQLite and PostgreSQL."""

from __future__ import annotations

import io
import json
import secrets
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import sqlalchemy as sa
from svc_helpers import auth

from service.db import Database
from service.measurements.models import Measurement, MeasurementChannel
from service.tenants.service import create_api_key
from solver.validation.channelset import MAX_CHANNELS, MAX_UPLOAD_BYTES

T_S = np.arange(50) * 1e-6
BFD_MM = 20.0 * np.sin(np.pi * np.arange(50) / 49.0)


def problem(r: Any, status: int) -> dict[str, Any]:
    assert r.status_code == status, r.text
    assert r.headers["content-type"].startswith("application/problem+json")
    body = r.json()
    assert body["status"] == status and body["detail"]
    return body


def counts(db: Database) -> tuple[int, int]:
    with db.session() as s:
        return (
            s.scalar(sa.select(sa.func.count()).select_from(Measurement)) or 0,
            s.scalar(sa.select(sa.func.count()).select_from(MeasurementChannel)) or 0,
        )


def csv_text(*, repeats: bool = False) -> str:
    lines = ["# cfc bfd 10000", "# sigma bfd 0.05"]
    if repeats:
        lines.append("time_s,bfd#1 [mm],bfd#2 [mm],right_lung.pressure [kPa]")
    else:
        lines.append("time_s,bfd [mm],right_lung.pressure [kPa]")
    for t, y in zip(T_S, BFD_MM, strict=True):
        cells = [f"{t:.6e}", f"{y:.6e}"] + ([f"{1.1 * y:.6e}"] if repeats else []) + ["1.5"]
        lines.append(",".join(cells))
    return "\n".join(lines) + "\n"


def upload(
    client: Any,
    key: str,
    filename: str,
    data: bytes | str,
    mapping: dict | None = None,
    **form: str,
) -> Any:
    fields = dict(form)
    if mapping is not None:
        fields["mapping"] = json.dumps(mapping)
    raw = data.encode() if isinstance(data, str) else data
    return client.post(
        "/v1/measurements", files={"file": (filename, raw)}, data=fields, headers=auth(key)
    )


def _kv(key: str, value: object) -> str:
    return f"{key:<28}:{value}"


def isomme_zip() -> bytes:
    """An ISO-MME test (``T1/T1.mme``, ``T1/Channel/T1.001`` and ``.002``) as a zip."""
    channels = [
        ("11CHST0000THDSXP", "Chest deflection", "mm", BFD_MM, "600"),
        ("11LUNGRI00THPRXP", "Lung pressure", "kPa", 1.5 + 0 * BFD_MM, "NOVALUE"),
    ]
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        zf.writestr(
            "T1/T1.mme",
            "\n".join([_kv("Data format edition number", "1.6"), _kv("Test number", "T1")]) + "\n",
        )
        for k, (code, label, unit, values, cfc) in enumerate(channels, start=1):
            header = [
                _kv("Channel code", code),
                _kv("Name of the channel", label),
                _kv("Channel frequency class", cfc),
                _kv("Unit", unit),
                _kv("Sampling interval", "1.000000E-06"),
                _kv("Time of first sample", "0.000000E+00"),
                _kv("Number of samples", len(values)),
            ]
            body = "\n".join(f"{v:.6E}" for v in values)
            zf.writestr(f"T1/Channel/T1.{k:03d}", "\n".join(header) + "\n" + body + "\n")
    return buf.getvalue()


NODOUT_COLS = (
    " nodal point  x-disp     y-disp      z-disp      x-vel       y-vel       z-vel"
    "      x-accl      y-accl      z-accl      x-coor      y-coor      z-coor"
)


def nodout_text(z_mm: np.ndarray) -> str:
    """An ASCII nodout (mm-ms-kg) of node 7 moving in -z by ``z_mm``."""
    lines = [" ls-dyna R13.0 date 01/01/2024", ""]
    for step, (t_ms, z) in enumerate(zip(T_S * 1e3, z_mm, strict=True), start=1):
        lines += [
            "",
            f" n o d a l   p r i n t   o u t   f o r   t i m e  s t e p{step:8d}"
            f"                              ( at time {t_ms:.7E} )",
            "",
            NODOUT_COLS,
            f"{7:10d}" + "".join(f"{v:12.4E}" for v in [0.0, 0.0, -z] + [0.0] * 9),
        ]
    return "\n".join(lines) + "\n"


def elout_text() -> str:
    """An ASCII elout of solid element 55 under uniaxial sig-xx (m-s-kg: Pa)."""
    lines = [" ls-dyna R13.0 date 01/01/2024"]
    for step, t in enumerate(T_S, start=1):
        lines += [
            "",
            " e l e m e n t   s t r e s s   c a l c u l a t i o n s   f o r   t i m e  s t e p"
            f"{step:9d}   ( at time {t:12.5E} )",
            "",
            " element  materl",
            "     ipt  stress       sig-xx      sig-yy      sig-zz      sig-xy      sig-yz"
            "      sig-zx                       yield",
            "           state                                                            "
            "      effsg      function",
            f"{55:8d}-{3:7d}",
            f"       1 {'elastic':<7s} "
            + "".join(f"{v:12.4E}" for v in (1e6 * step, 0, 0, 0, 0, 0))
            + f"{0.0:14.4E}{0.0:14.4E}",
        ]
    return "\n".join(lines) + "\n"


def binout_bytes(tmp_path: Path) -> bytes:
    """A binout nodout database of node 7 (SI units), written with lasso-python's LSDA."""
    from lasso.dyna.lsda_py3 import Lsda

    path = tmp_path / "binout"
    lsda = Lsda(str(path), "w")
    lsda.cd("/nodout/metadata")
    lsda.write("ids", Lsda.I4, [7])
    for k, t in enumerate(T_S, start=1):
        lsda.cd(f"/nodout/d{k:06d}")
        lsda.write("time", Lsda.R8, [float(t)])
        lsda.write("cycle", Lsda.I4, [k])
        lsda.write("z_displacement", Lsda.R8, [-1e-3 * float(BFD_MM[k - 1])])
    lsda.close()
    return path.read_bytes()


def test_csv_upload_and_read_back(client: Any, tenant: tuple[int, str], db: Database) -> None:
    r = upload(client, tenant[1], "shot1.csv", csv_text(repeats=True), name="B1 shot 1")
    assert r.status_code == 201, r.text
    body = r.json()
    assert r.headers["location"] == f"/v1/measurements/{body['id']}"
    chans = {c["name"]: c for c in body["channels"]}
    assert list(chans) == ["bfd", "right_lung.pressure"]
    assert chans["bfd"]["unit"] == "m" and chans["bfd"]["repeats"] == 2
    assert chans["bfd"]["cfc"] == 10000 and chans["bfd"]["sigma"] == pytest.approx(5e-5)
    assert chans["right_lung.pressure"]["unit"] == "Pa" and chans["bfd"]["n_samples"] == 50
    got = client.get(r.headers["location"], headers=auth(tenant[1]))
    assert got.status_code == 200
    again = got.json()
    assert again["channels"] == body["channels"]
    assert again["format"] == "csv" and again["source_filename"] == "shot1.csv"
    assert again["name"] == "B1 shot 1" and len(again["sha256"]) == 64
    # The stored blobs decode to the SI values (mean of the two repeats).
    from service.measurements import service

    with db.session() as s:
        cs = service.load_channels(
            s, service.get_measurement(s, tenant_id=tenant[0], measurement_id=body["id"])
        )
    np.testing.assert_allclose(cs["bfd"].values, 1.05e-3 * BFD_MM, rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(cs["right_lung.pressure"].values, 1500.0)


def test_isomme_zip_with_mapping(client: Any, tenant: tuple[int, str]) -> None:
    r = upload(
        client,
        tenant[1],
        "T1.zip",
        isomme_zip(),
        mapping={"11CHST0000THDSXP": "bfd", "Lung pressure": "right_lung.pressure"},
    )
    assert r.status_code == 201, r.text
    chans = {c["name"]: c for c in r.json()["channels"]}
    assert set(chans) == {"bfd", "right_lung.pressure"}
    assert chans["bfd"]["cfc"] == 600 and chans["bfd"]["unit"] == "m"
    assert r.json()["format"].startswith("iso")


def test_lsdyna_nodout_elout_and_binout(
    client: Any, tenant: tuple[int, str], tmp_path: Path
) -> None:
    r = upload(
        client,
        tenant[1],
        "nodout",
        nodout_text(BFD_MM),
        mapping={"units": "mm-ms-kg", "7:z_disp": {"channel": "bfd", "scale": -1}},
    )
    assert r.status_code == 201, r.text
    (bfd,) = r.json()["channels"]
    assert bfd["name"] == "bfd" and bfd["n_samples"] == 50
    assert bfd["t_end_us"] == pytest.approx(49.0)
    r = upload(client, tenant[1], "elout", elout_text(), mapping={"55:sig_xx": "rib.stress"})
    assert r.status_code == 201, r.text
    assert [c["name"] for c in r.json()["channels"]] == ["rib.stress"]
    r = upload(
        client,
        tenant[1],
        "binout",
        binout_bytes(tmp_path),
        mapping={"nodout:7:z_disp": {"channel": "bfd", "scale": -1}},
    )
    assert r.status_code == 201, r.text
    assert r.json()["format"] == "lsdyna-binout"
    assert [c["name"] for c in r.json()["channels"]] == ["bfd"]


def test_json_channels(client: Any, tenant: tuple[int, str]) -> None:
    values: list[float | None] = [float(v) for v in BFD_MM]
    values[3] = None
    body = {
        "name": "typed in",
        "channels": [
            {
                "name": "bfd",
                "unit": "mm",
                "time_s": T_S.tolist(),
                "values": values,
                "cfc": 10000,
                "sigma": 0.1,
            },
        ],
    }
    r = client.post("/v1/measurements", json=body, headers=auth(tenant[1]))
    assert r.status_code == 201, r.text
    (bfd,) = r.json()["channels"]
    assert bfd["unit"] == "m" and bfd["missing_samples"] == 1
    assert bfd["sigma"] == pytest.approx(1e-4) and r.json()["format"] == "json"


@pytest.mark.parametrize(
    "change, field",
    [
        ({"unit": "Pa"}, "channels[0].unit"),
        ({"unit": "furlong"}, "channels[0].unit"),
        ({"values": [1.0, 2.0]}, "channels[0].values"),
        ({"time_s": [0.0, 1e-6, 1e-6] + [2e-6] * 47}, "channels[0].time_s[2]"),
        ({"name": "bfd#2"}, "channels[0].name"),
        ({"colour": "red"}, "channels[0].colour"),
        ({"cfc": -1}, "channels[0].cfc"),
    ],
)
def test_bad_json_channels_name_the_field(
    client: Any, tenant: tuple[int, str], db: Database, change: dict, field: str
) -> None:
    chan = {"name": "bfd", "unit": "mm", "time_s": T_S.tolist(), "values": BFD_MM.tolist()}
    r = client.post(
        "/v1/measurements", json={"channels": [{**chan, **change}]}, headers=auth(tenant[1])
    )
    body = problem(r, 422)
    assert body["errors"][0]["field"] == field, body
    assert counts(db) == (0, 0)


def test_broken_files_name_file_line_and_field_and_store_nothing(
    client: Any, tenant: tuple[int, str], db: Database
) -> None:
    lines = csv_text().splitlines()
    lines[5] = lines[5].replace("1.5", "1.5x")  # line 6, the pressure column
    body = problem(upload(client, tenant[1], "bad.csv", "\n".join(lines)), 422)
    assert body["file"] == "bad.csv" and body["line"] == 6
    assert "right_lung.pressure" in body["field"]
    assert "bad.csv" in body["detail"] and "line 6" in body["detail"]
    assert "right_lung.pressure" in body["detail"]

    bad_header = csv_text().replace("bfd [mm]", "bfd [furlong]")
    body = problem(upload(client, tenant[1], "units.csv", bad_header), 422)
    assert body["line"] == 3 and "bfd" in body["field"]

    nodout = nodout_text(BFD_MM).splitlines()
    row = next(i for i, s in enumerate(nodout) if s.startswith(f"{7:10d}"))
    nodout[row] = nodout[row][:40]
    body = problem(
        upload(client, tenant[1], "nodout", "\n".join(nodout), mapping={"7:z_disp": "bfd"}), 422
    )
    assert body["file"] == "nodout" and body["line"] == row + 1 and body["field"]

    body = problem(
        upload(client, tenant[1], "T1.zip", isomme_zip(), mapping={"11CHST0000THDSXP": "bfd#x"}),
        422,
    )
    assert body["field"] == "mapping['11CHST0000THDSXP']"

    body = problem(upload(client, tenant[1], "T1.zip", b"PK\x03\x04 not a zip"), 422)
    assert "T1.zip" in body["detail"]

    r = client.post(
        "/v1/measurements",
        files={"file": ("a.csv", csv_text())},
        data={"mapping": "{not json"},
        headers=auth(tenant[1]),
    )
    assert problem(r, 422)["errors"][0]["field"] == "mapping"
    r = client.post("/v1/measurements", data={"name": "no file"}, headers=auth(tenant[1]))
    assert problem(r, 422)["errors"][0]["field"] == "file"
    r = client.post(
        "/v1/measurements",
        content=b"time_s",
        headers={**auth(tenant[1]), "Content-Type": "text/csv"},
    )
    problem(r, 415)
    assert counts(db) == (0, 0)


def test_size_and_channel_count_limits(client: Any, tenant: tuple[int, str], db: Database) -> None:
    # A file just over 50 MiB inside a body the route accepts: 413 naming the file and limit.
    body = problem(upload(client, tenant[1], "big.csv", b"0" * (MAX_UPLOAD_BYTES + 10)), 413)
    assert "big.csv" in body["detail"] and "50 MiB" in body["detail"]
    # A body over the route's limit is refused before it is read.
    r = client.post(
        "/v1/measurements",
        content=b"0" * (MAX_UPLOAD_BYTES + 2 * 2**20),
        headers={**auth(tenant[1]), "Content-Type": "application/json"},
    )
    problem(r, 413)
    header = "time_s," + ",".join(f"gauge{k}.disp [mm]" for k in range(MAX_CHANNELS + 1))
    rows = [f"{t:e}," + ",".join("1.0" for _ in range(MAX_CHANNELS + 1)) for t in T_S[:3]]
    body = problem(upload(client, tenant[1], "wide.csv", "\n".join([header, *rows])), 422)
    assert f"limit is {MAX_CHANNELS}" in body["detail"] and "wide.csv" in body["detail"]
    assert counts(db) == (0, 0)
    # Other routes keep the 1 MiB default.
    r = client.post(
        "/v1/jobs",
        content=b"{" + b" " * (2 << 20) + b"}",
        headers={**auth(tenant[1]), "Content-Type": "application/json"},
    )
    problem(r, 413)


def test_another_tenants_measurement_is_not_found(
    client: Any, tenant: tuple[int, str], db: Database
) -> None:
    r = upload(client, tenant[1], "shot1.csv", csv_text())
    assert r.status_code == 201
    with db.session(write=True) as s:
        _, other = create_api_key(s, tenant_name=f"other-{secrets.token_hex(3)}")
    assert problem(client.get(r.headers["location"], headers=auth(other)), 404)
    assert client.get(r.headers["location"], headers=auth(tenant[1])).status_code == 200
    assert client.get(r.headers["location"]).status_code == 401
