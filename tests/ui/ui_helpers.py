"""Helpers of the page tests: the CSRF token of a page, signing a client in."""

from __future__ import annotations

import re
from typing import Any

CSRF = re.compile(r'name="csrf_token" value="([^"]+)"')


def csrf_of(html: str) -> str:
    found = CSRF.search(html)
    assert found, "the page has no CSRF field"
    return found.group(1)


def sign_in(client: Any, key: str) -> str:
    """Sign ``client`` in with ``key``; returns the session's CSRF token."""
    r = client.get("/ui/signin")
    assert r.status_code == 200, r.text
    r = client.post(
        "/ui/signin",
        data={"api_key": key, "csrf_token": csrf_of(r.text), "next": "/ui/jobs"},
        follow_redirects=False,
    )
    assert r.status_code == 303 and r.headers["location"] == "/ui/jobs", r.text
    r = client.get("/ui/jobs")
    assert r.status_code == 200, r.text
    return csrf_of(r.text)
