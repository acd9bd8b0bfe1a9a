"""Tenant and API-key logic: create, list, revoke and rotate keys; the tenant behind a key."""

from __future__ import annotations

import hashlib
import secrets
from dataclasses import dataclass
from datetime import datetime

import sqlalchemy as sa
from sqlalchemy.orm import Session

from ..db import utcnow
from .models import ApiKey, Tenant

KEY_PREFIX = "babt_"


class NoSuchKey(LookupError):
    """No key (or no tenant) matches what was asked for; the message says which."""


@dataclass(frozen=True)
class KeyInfo:
    """One stored key as ``babt keys list`` shows it (never the key itself)."""

    id: int
    tenant: str
    prefix: str
    created_at: datetime
    revoked_at: datetime | None


def hash_key(key: str) -> str:
    """SHA-256 of a key: keys are 256-bit random, so a fast hash is enough (no dictionary)."""
    return hashlib.sha256(key.encode()).hexdigest()


def create_api_key(session: Session, *, tenant_name: str) -> tuple[Tenant, str]:
    """Create the tenant if new and a new key for it; returns the tenant and the key in clear."""
    tenant = session.scalar(sa.select(Tenant).where(Tenant.name == tenant_name))
    if tenant is None:
        tenant = Tenant(name=tenant_name)
        session.add(tenant)
        session.flush()
    key = KEY_PREFIX + secrets.token_urlsafe(32)
    session.add(ApiKey(tenant_id=tenant.id, key_sha256=hash_key(key), prefix=key[:12]))
    session.commit()
    return tenant, key


def list_api_keys(session: Session, *, tenant_name: str | None = None) -> list[KeyInfo]:
    """Every stored key (or one tenant's), oldest first."""
    query = (
        sa.select(ApiKey.id, Tenant.name, ApiKey.prefix, ApiKey.created_at, ApiKey.revoked_at)
        .join(Tenant, Tenant.id == ApiKey.tenant_id)
        .order_by(ApiKey.id)
    )
    if tenant_name is not None:
        query = query.where(Tenant.name == tenant_name)
    return [KeyInfo(*row) for row in session.execute(query).all()]


def revoke_api_key(session: Session, *, key_id: str) -> tuple[KeyInfo, bool]:
    """Revoke the key with this id (the number ``list`` shows) or prefix (``babt_xxxxxxx``).

    Returns the key and whether it was revoked now (False: it already was).
    """
    query = sa.select(ApiKey).with_for_update()
    if key_id.isdigit():
        query = query.where(ApiKey.id == int(key_id))
    else:
        query = query.where(ApiKey.prefix == key_id[:12])
    rows = session.scalars(query).all()
    if not rows:
        raise NoSuchKey(f"no API key {key_id!r} (see 'babt keys list')")
    if len(rows) > 1:
        raise NoSuchKey(f"{len(rows)} keys start with {key_id!r}: give the key id")
    (row,) = rows
    now_revoked = row.revoked_at is None
    if now_revoked:
        row.revoked_at = utcnow()
    tenant = session.get_one(Tenant, row.tenant_id)
    info = KeyInfo(row.id, tenant.name, row.prefix, row.created_at, row.revoked_at)
    session.commit()
    return info, now_revoked


def rotate_api_key(session: Session, *, tenant_name: str) -> tuple[str, list[int]]:
    """A new key for an existing tenant, every other unrevoked key of it revoked, in one
    transaction; returns the new key in clear and the ids of the keys revoked."""
    tenant = session.scalar(sa.select(Tenant).where(Tenant.name == tenant_name))
    if tenant is None:
        raise NoSuchKey(f"no tenant {tenant_name!r} (create one with 'babt keys create')")
    old = session.scalars(
        sa.select(ApiKey)
        .where(ApiKey.tenant_id == tenant.id, ApiKey.revoked_at.is_(None))
        .with_for_update()
    ).all()
    now = utcnow()
    for row in old:
        row.revoked_at = now
    key = KEY_PREFIX + secrets.token_urlsafe(32)
    session.add(ApiKey(tenant_id=tenant.id, key_sha256=hash_key(key), prefix=key[:12]))
    session.commit()
    return key, [row.id for row in old]


def tenant_for_key(session: Session, *, key: str) -> Tenant | None:
    """The tenant owning an unrevoked key, or None."""
    row = session.execute(
        sa.select(Tenant.id, Tenant.name)
        .join(ApiKey, ApiKey.tenant_id == Tenant.id)
        .where(ApiKey.key_sha256 == hash_key(key), ApiKey.revoked_at.is_(None))
    ).first()
    return None if row is None else Tenant(id=row.id, name=row.name)
