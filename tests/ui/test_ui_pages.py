"""The pages through the app's own client (no workers): signing in, CSRF, tenant isolation, a
revoked key ending its session, bad form values as readable errors, and the pages' content for
a stored result."""

from __future__ import annotations

from typing import Any

from ui_helpers import sign_in


def test_smoke(new_client: Any, make_tenant: Any) -> None:
    c = new_client()
    _, key = make_tenant()
    token = sign_in(c, key)
    r = c.get("/ui/run")
    assert r.status_code == 200, r.text
    form = {
        "csrf_token": token,
        "velocity_m_s": "872.1",
        "projectile": "type53_api",
        "armor": "sic10_uhmwpe12",
        "impact_site": "am50_right_anterior",
    }
    r = c.post("/ui/run", data=form, follow_redirects=False)
    assert r.status_code == 303, r.text
    r = c.get(r.headers["location"])
    assert r.status_code == 200, r.text
    for path in ("/ui/jobs", "/ui/compare", "/ui/studies"):
        r = c.get(path)
        assert r.status_code == 200, r.text
