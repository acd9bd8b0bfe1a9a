"""Errors of the validation library: a measurement file that cannot be imported."""

from __future__ import annotations


class MeasurementError(ValueError):
    """A measurement file (or mapping) that breaks its format; nothing of it is imported.

    ``file`` is the file's name (inside a zip: ``archive.zip:path/inside``), ``line`` the 1-based
    line number when there is one, ``field`` the column, header key or mapping key at fault.
    The message names all three, so a user can find the spot without reading code.
    """

    def __init__(
        self,
        message: str,
        *,
        file: str | None = None,
        line: int | None = None,
        field: str | None = None,
    ) -> None:
        where = []
        if file:
            where.append(str(file))
        if line is not None:
            where.append(f"line {line}")
        if field:
            where.append(f"field '{field}'")
        prefix = ", ".join(where)
        super().__init__(f"{prefix}: {message}" if prefix else message)
        self.file = file
        self.line = line
        self.field = field
        self.message = message


class ComparisonError(ValueError):
    """A comparison that cannot be made: a channel missing from the model or the measurement,
    no common time window, or a CFC class the model's sampling cannot carry."""
