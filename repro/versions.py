"""A table's columns declared once, each with the version it came in, and how older ones read.

A :class:`Versions` holds a one-row table's :class:`Column` list and one migration per version
after the first. A stored table carries no version: its columns say it (each version adds at
least one column, so every version's column set is its own), and the file is never rewritten.
Reading a table of version v runs the migrations v + 1, v + 2, ... in turn up to the newest.

A migration is ``(table, schema) -> table``: the table of the version before, and the schema of
its own version; it returns the table with its version's columns added (:func:`unknown` adds
them null: the run that made the table did not compute them). A row whose migrated columns are
null reads as the version it was made in (:meth:`Versions.version_of`), so what is compared
with it is taken to that version first (:meth:`Versions.like`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import pyarrow as pa

Migration = Callable[[pa.Table, pa.Schema], pa.Table]


@dataclass(frozen=True)
class Column:
    """One column: its name, its type, the version it came in, whether a run may leave it null."""

    name: str
    type: pa.DataType
    since: int = 1
    nullable: bool = False


def unknown(table: pa.Table, schema: pa.Schema) -> pa.Table:
    """A migration: the columns of ``schema`` that ``table`` lacks, added null."""
    for field in schema:
        if field.name not in table.column_names:
            table = table.append_column(field, pa.nulls(table.num_rows, field.type))
    return table


@dataclass(frozen=True)
class Versions:
    """A table's columns (in stored order) and the migration to each version after the first."""

    columns: tuple[Column, ...]
    migrations: Mapping[int, Migration]

    def __post_init__(self) -> None:  # noqa: D105
        later = set(range(2, self.version + 1))
        if set(self.migrations) != later:
            raise ValueError(f"versions {sorted(later)} need one migration each, got "
                             f"{sorted(self.migrations)}")
        for version in range(1, self.version + 1):
            if not any(c.since == version and not c.nullable for c in self.columns):
                raise ValueError(f"version {version} adds no column a run always fills")

    @property
    def version(self) -> int:
        """The newest version."""
        return max(c.since for c in self.columns)

    def schema(self, version: int | None = None) -> pa.Schema:
        """The columns of ``version`` (the newest by default), in stored order."""
        version = self.version if version is None else version
        return pa.schema([(c.name, c.type) for c in self.columns if c.since <= version])

    def added(self, version: int) -> tuple[str, ...]:
        """The names of the columns that came in after ``version``."""
        return tuple(c.name for c in self.columns if c.since > version)

    def stored_version(self, schema: pa.Schema) -> int | None:
        """The version whose columns ``schema`` holds exactly, None if none's."""
        schema = schema.remove_metadata()
        return next((v for v in range(1, self.version + 1) if schema.equals(self.schema(v))),
                    None)

    def migrate(self, table: pa.Table, version: int) -> pa.Table:
        """A table of ``version`` read in the newest: each later version's migration in turn."""
        for later in range(version + 1, self.version + 1):
            schema = self.schema(later)
            table = self.migrations[later](table, schema).select(schema.names)
            if not table.schema.remove_metadata().equals(schema):
                raise TypeError(f"the migration to version {later} made {table.schema}")
        return table

    def version_of(self, row: Mapping[str, object]) -> int:
        """The version a row read in the newest was made in: its later columns not null."""
        version = 1
        while version < self.version and all(
                row.get(c.name) is not None for c in self.columns
                if c.since == version + 1 and not c.nullable):
            version += 1
        return version

    def like(self, table: pa.Table, row: Mapping[str, object]) -> pa.Table:
        """``table`` (the newest version) as a table of ``row``'s version reads: to compare."""
        version = self.version_of(row)
        if version == self.version:
            return table
        return self.migrate(table.select(self.schema(version).names), version)
