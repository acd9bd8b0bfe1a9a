"""Tenant and API-key logic: create a key, find the tenant behind a presented key."""

from __future__ import annotations

import hashlib
import secrets

import sqlalchemy as sa
from sqlalchemy.orm import Session

from .models import ApiKey, Tenant

KEY_PREFIX = "babt_"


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


def tenant_for_key(session: Session, *, key: str) -> Tenant | None:
    """The tenant owning an unrevoked key, or None."""
    row = session.execute(
        sa.select(Tenant.id, Tenant.name)
        .join(ApiKey, ApiKey.tenant_id == Tenant.id)
        .where(ApiKey.key_sha256 == hash_key(key), ApiKey.revoked_at.is_(None))
    ).first()
    return None if row is None else Tenant(id=row.id, name=row.name)
