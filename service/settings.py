"""Service settings from the environment (pydantic-settings).

``DATABASE_URL`` is any SQLAlchemy URL; every other setting is ``BABT_<NAME>``.
"""

from __future__ import annotations

from functools import lru_cache

from pydantic import AliasChoices, Field
from pydantic_settings import BaseSettings, SettingsConfigDict


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="BABT_", extra="ignore", populate_by_name=True)

    database_url: str = Field(
        default="sqlite:///./babt.db",
        validation_alias=AliasChoices("DATABASE_URL", "BABT_DATABASE_URL"),
    )
    lease_seconds: float = Field(default=30.0, gt=0)
    heartbeat_seconds: float = Field(default=5.0, gt=0)
    max_attempts: int = Field(default=3, ge=1)
    poll_seconds: float = Field(default=0.1, gt=0)
    stop_grace_seconds: float = Field(default=10.0, ge=0)
    reuse_results: bool = True
    warm_up: bool = True
    max_body_bytes: int = Field(default=1 << 20, gt=0)
    db_connect_timeout_s: int = Field(default=5, ge=1)
    sqlite_busy_timeout_ms: int = Field(default=30_000, ge=0)
    kind_modules: str = ""
    """Comma-separated modules imported by each worker to register extra job kinds."""
    worker_alive_file: str = ""
    """When set, the worker supervisor touches this file while its processes are alive."""


@lru_cache
def get_settings() -> Settings:
    """The process's settings, read once from the environment."""
    return Settings()
