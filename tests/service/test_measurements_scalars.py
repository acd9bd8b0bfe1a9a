"""POST/GET/DELETE /v1/measurements with scalar results (FORMATS.md "Scalar results"): a
multipart ``scalars`` part in the CSV or JSON form, alone or beside a channel file, a JSON
``scalars`` list; a wrong pointer, statistic or set-up is a 422 naming the scalar and its field
and stores nothing; read back, listed and deleted with the measurement. SQLite and PostgreSQL."""

from __future__ import annotations

import json
from typing import Any

import sqlalchemy as sa
from svc_helpers import auth

from service.db import Database
from service.measurements.models import Measurement, MeasurementScalar

REPORT_CSV = (
    "# test report T42: clay BFD and the VC maximum\n"
    "name,setup,pointer,channel,statistic,value,unit,sigma,band_low,band_high,source\n"
    "clay_bfd,free_standing,/bfd/peak_mm,,,38,mm,2,,,test report T42\n"
    "vc_max,thorax,,vc_local,max,,m/s,,0.2,0.3,test report T42\n"
)
ORDER = {
    "name": "stage_iii",
    "setup": "thorax",
    "events": [
        {"pointer": "/peaks/costal_cartilage.front.pressure/t_onset_us"},
        {"pointer": "/peaks/right_lung.pressure/t_onset_us"},
        {"channel": "heart.pressure", "statistic": "t_onset_us"},
    ],
    "unit": "us",
    "sigma": 1.0,
}


def counts(db: Database) -> tuple[int, int]:
    with db.session() as s:
        return (
            s.scalar(sa.select(sa.func.count()).select_from(Measurement)) or 0,
            s.scalar(sa.select(sa.func.count()).select_from(MeasurementScalar)) or 0,
        )


def problem(r: Any, status: int) -> dict[str, Any]:
    assert r.status_code == status, r.text
    assert r.headers["content-type"].startswith("application/problem+json")
    return r.json()


def test_scalar_only_csv_upload_read_back_list_and_delete(
    client: Any, tenant: tuple[int, str], db: Database
) -> None:
    key = tenant[1]
    r = client.post(
        "/v1/measurements",
        files={"scalars": ("t42.csv", REPORT_CSV.encode())},
        data={"name": "T42"},
        headers=auth(key),
    )
    assert r.status_code == 201, r.text
    body = r.json()
    assert body["channels"] == [] and body["name"] == "T42"
    bfd, vc = body["scalars"]
    assert bfd == {
        "name": "clay_bfd", "kind": "pointer", "setup": "free_standing",
        "pointer": "/bfd/peak_mm", "value": 38.0, "unit": "mm", "sigma": 2.0,
        "source": "test report T42",
    }  # fmt: skip
    assert (vc["kind"], vc["channel"], vc["statistic"]) == ("statistic", "vc_local", "max")
    assert vc["value"] == 0.25 and abs(vc["sigma"] - 0.025) < 1e-12
    m_id = body["id"]
    got = client.get(f"/v1/measurements/{m_id}", headers=auth(key)).json()
    assert [s["name"] for s in got["scalars"]] == ["clay_bfd", "vc_max"]
    assert got["scalars"][0] == bfd
    listed = client.get("/v1/measurements", headers=auth(key)).json()["items"]
    assert [s["name"] for s in listed[0]["scalars"]] == ["clay_bfd", "vc_max"]
    with db.session() as s:
        assert s.get_one(Measurement, m_id).n_scalars == 2
    assert counts(db) == (1, 2)
    assert client.delete(f"/v1/measurements/{m_id}", headers=auth(key)).status_code == 204
    assert counts(db) == (0, 0)


def test_scalars_beside_channels_and_as_json(client: Any, tenant: tuple[int, str]) -> None:
    key = tenant[1]
    csv_text = "time_s,bfd [mm]\n0,0\n1e-6,0.5\n2e-6,1.0\n"
    scalars = json.dumps({"scalars": [ORDER]})
    r = client.post(
        "/v1/measurements",
        files={"file": ("bfd.csv", csv_text.encode()), "scalars": ("s.json", scalars.encode())},
        headers=auth(key),
    )
    assert r.status_code == 201, r.text
    body = r.json()
    assert [c["name"] for c in body["channels"]] == ["bfd"]
    assert body["scalars"][0]["kind"] == "order" and body["scalars"][0]["value"] == 0.0
    assert body["scalars"][0]["events"][2] == {"channel": "heart.pressure",
                                               "statistic": "t_onset_us"}  # fmt: skip
    # a text field works as the part too
    r = client.post("/v1/measurements", data={"scalars": REPORT_CSV}, headers=auth(key))
    assert r.status_code == 201, r.text
    assert len(r.json()["scalars"]) == 2
    r = client.post(
        "/v1/measurements", json={"name": "report", "scalars": [ORDER]}, headers=auth(key)
    )
    assert r.status_code == 201, r.text
    assert r.json()["scalars"][0]["name"] == "stage_iii" and r.json()["channels"] == []


def test_a_wrong_pointer_statistic_or_setup_is_a_422_naming_it(
    client: Any, tenant: tuple[int, str], db: Database
) -> None:
    key = tenant[1]
    bad = REPORT_CSV.replace("/bfd/peak_mm", "/bfd/peak_in")
    body = problem(
        client.post("/v1/measurements", files={"scalars": ("t42.csv", bad.encode())},
                    headers=auth(key)),
        422,
    )  # fmt: skip
    assert "/bfd/peak_in" in body["detail"] and "t42.csv" in body["detail"]
    assert body["errors"][0]["field"] == "scalars[0].pointer" and body["line"] == 3
    vc = {"name": "vc", "setup": "thorax", "channel": "vc_local", "statistic": "max",
          "value": 1.0, "unit": "m/s", "sigma": 0.1}  # fmt: skip
    for field, scalar, named in (
        ("scalars[0].statistic", {**vc, "statistic": "median"}, "median"),
        ("scalars[0].channel", {**vc, "channel": "vc_locale"}, "vc_locale"),
        ("scalars[1].setup", {**vc, "name": "w", "setup": "clay_box"}, "clay_box"),
        ("scalars[0].events[0].pointer", {**ORDER, "events": [{"pointer": "/nope"},
                                                             ORDER["events"][1]]}, "/nope"),
    ):  # fmt: skip
        scalars = [vc, scalar] if field.startswith("scalars[1]") else [scalar]
        r = client.post("/v1/measurements", json={"scalars": scalars}, headers=auth(key))
        body = problem(r, 422)
        assert body["errors"][0]["field"] == field, body
        assert named in body["detail"], body
    # neither channels nor scalars
    body = problem(client.post("/v1/measurements", json={"name": "x"}, headers=auth(key)), 422)
    assert body["errors"][0]["field"] == "channels"
    assert counts(db) == (0, 0)  # nothing was stored
