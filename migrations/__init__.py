"""Alembic migrations: the only way the schema is made (``babt serve``/``worker`` upgrade).

A package installed with ``service`` (its template and ``versions`` ship as package data), found
by import: ``service.migrate`` and alembic.ini name it ``migrations:.``.
"""
