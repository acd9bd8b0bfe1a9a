"""What the database cannot store is a 422 (or 404) problem naming the field, never a 500:
integers beyond a 32-bit INTEGER, NUL characters in text (PostgreSQL refuses them), on every
route that takes them. SQLite and PostgreSQL."""

from __future__ import annotations

import json
from typing import Any

import pytest
from svc_helpers import SHORT_SPEC, TINY_CSV, auth, problem


def fields(body: dict[str, Any]) -> list[str]:
    return [e["field"] for e in body["errors"]]


@pytest.mark.parametrize("n", ["99999999999999999999999", "2147483648", "-1"])
def test_revision_numbers_beyond_an_integer_are_refused(
    client: Any, tenant: tuple[int, str], ids: dict[str, str], n: str
) -> None:
    r = client.get(f"/v1/studies/{ids['study']}/revisions/{n}", headers=auth(tenant[1]))
    assert r.status_code in (404, 422), r.text
    body = problem(r, r.status_code)
    if r.status_code == 422:
        assert fields(body) == ["n"]


def test_shot_beyond_an_integer_is_refused(client: Any, tenant: tuple[int, str]) -> None:
    r = client.get("/v1/jobs/x/histories?shot=99999999999999999999999", headers=auth(tenant[1]))
    assert fields(problem(r, 422)) == ["shot"]


def test_nul_in_text_fields_is_a_422_naming_the_field(
    client: Any, tenant: tuple[int, str], ids: dict[str, str]
) -> None:
    h = auth(tenant[1])
    m = ids["measurement"]
    r = client.post(
        "/v1/studies", json={"measurement_id": m, "spec": SHORT_SPEC, "name": "B\x001"}, headers=h
    )
    assert fields(problem(r, 422)) == ["name"]
    r = client.post(f"/v1/studies/{ids['study']}/revisions", json={"note": "a\x00b"}, headers=h)
    assert fields(problem(r, 422)) == ["note"]
    r = client.post(
        "/v1/measurements",
        files={"file": ("m.csv", TINY_CSV)},
        data={"mapping": json.dumps({"bfd": "bf\x00d"})},
        headers=h,
    )
    assert "mapping" in problem(r, 422)["detail"]
    r = client.post(
        "/v1/measurements", files={"file": ("m.csv", TINY_CSV)}, data={"name": "a\x00"}, headers=h
    )
    assert fields(problem(r, 422)) == ["name"]
    channel = {"name": "bfd", "unit": "mm", "time_s": [0, 1e-6], "values": [0, 1]}
    r = client.post("/v1/measurements", json={"name": "a\x00", "channels": [channel]}, headers=h)
    assert fields(problem(r, 422)) == ["name"]
    r = client.post(
        "/v1/comparisons", json={"measurement_id": "a\x00", "spec": SHORT_SPEC}, headers=h
    )
    assert fields(problem(r, 422)) == ["measurement_id"]
    r = client.post("/v1/jobs", json=SHORT_SPEC, headers={**h, "Idempotency-Key": "k\x00"})
    assert fields(problem(r, 422)) == ["Idempotency-Key"]


@pytest.mark.parametrize(
    ("path", "field"),
    [
        ("/v1/jobs/a%00b", "job_id"),
        ("/v1/jobs/a%00b/result", "job_id"),
        ("/v1/studies/a%00b", "study_id"),
        ("/v1/measurements/a%00b", "measurement_id"),
        ("/v1/comparisons/a%00b", "comparison_id"),
    ],
)
def test_nul_in_a_path_id_is_a_422(
    client: Any, tenant: tuple[int, str], path: str, field: str
) -> None:
    assert fields(problem(client.get(path, headers=auth(tenant[1])), 422)) == [field]


def test_a_channel_the_model_does_not_have_is_refused_at_upload(
    client: Any, tenant: tuple[int, str]
) -> None:
    h = auth(tenant[1])
    channel = {"name": "nosuch.channel", "unit": "mm", "time_s": [0, 1e-6], "values": [0, 1]}
    r = client.post("/v1/measurements", json={"channels": [channel]}, headers=h)
    body = problem(r, 422)
    assert fields(body) == ["channels[0].name"] and "nosuch.channel" in body["detail"]
    r = client.post(
        "/v1/measurements",
        files={"file": ("m.csv", TINY_CSV)},
        data={"mapping": json.dumps({"bfd": "../../x"})},
        headers=h,
    )
    body = problem(r, 422)
    assert fields(body) == ["mapping['bfd']"] and "../../x" in body["detail"]
    csv = TINY_CSV.replace("bfd [mm]", "gauge.disp [mm]")
    r = client.post("/v1/measurements", files={"file": ("m.csv", csv)}, headers=h)
    assert "gauge.disp" in problem(r, 422)["detail"]


def test_sequence_channels_stay_valid(client: Any, tenant: tuple[int, str]) -> None:
    h = auth(tenant[1])
    channels = [
        {"name": f"shot{k}.bfd", "unit": "mm", "time_s": [0, 1e-6], "values": [0, 1]}
        for k in (1, 2)
    ]
    r = client.post("/v1/measurements", json={"channels": channels}, headers=h)
    assert r.status_code == 201, r.text
    assert [c["name"] for c in r.json()["channels"]] == ["shot1.bfd", "shot2.bfd"]
    channels[0]["name"] = "shot0.bfd"
    r = client.post("/v1/measurements", json={"channels": channels}, headers=h)
    assert fields(problem(r, 422)) == ["channels[0].name"]
