"""Alembic migrations: the only way the schema is made (``babt serve``/``worker`` upgrade)."""
