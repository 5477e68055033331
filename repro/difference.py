"""What differs between a table as stored and as made again, said in one line.

:func:`describe` names the rows that differ (the first and how many), the columns they differ
in, and the largest difference of a number among them, with both values: what a replay that
does not match prints, so that the first look tells a rounding-sized change in one row from a
run that went another way.
"""

from __future__ import annotations

import math
from typing import Any

import pyarrow as pa


def describe(name: str, stored: pa.Table | None, made: pa.Table | None) -> str | None:
    """One line on how ``made`` differs from ``stored`` (data only), or None if it does not."""
    if stored is None or made is None:
        return f"{name}: {'stored only' if made is None else 'made only'}"
    stored, made = stored.replace_schema_metadata(None), made.replace_schema_metadata(None)
    if stored.equals(made):
        return None
    if stored.schema.names != made.schema.names:
        gone = [c for c in stored.schema.names if c not in made.schema.names]
        new = [c for c in made.schema.names if c not in stored.schema.names]
        return (f"{name}: columns differ (stored only: {', '.join(gone) or 'none'}; made only: "
                f"{', '.join(new) or 'none'})")
    rows, columns, largest = set(), [], None
    for column in stored.schema.names:
        old, new = stored.column(column).to_pylist(), made.column(column).to_pylist()
        differing = [r for r in range(min(len(old), len(new))) if not _same(old[r], new[r])]
        if differing:
            columns.append(column)
            rows.update(differing)
        for r in differing:
            gap = _gap(old[r], new[r])
            if gap is not None and not math.isnan(gap) and (largest is None or gap > largest[0]):
                largest = (gap, column, r, old[r], new[r])
    counts = "" if stored.num_rows == made.num_rows else \
        f"; {stored.num_rows} rows stored, {made.num_rows} made"
    if not rows:
        if counts:
            return f"{name}: the first {min(stored.num_rows, made.num_rows)} rows equal{counts}"
        return f"{name}: the column types differ ({stored.schema} / {made.schema})"
    line = (f"{name}: {len(rows)} of {stored.num_rows} rows differ (first: row {min(rows)}), in "
            f"{', '.join(columns)}{counts}")
    if largest is not None:
        gap, column, r, old, new = largest
        shown = (f" ({old!r} stored, {new!r} made)" if not isinstance(old, list) else "")
        line += f"; largest difference {gap:.3g} in {column}, row {r}{shown}"
    return line


def _same(a: Any, b: Any) -> bool:
    """Equal values, NaN equal to NaN (pyarrow's equality of tables)."""
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return a == b


def _gap(a: Any, b: Any) -> float | None:
    """The largest absolute difference of two numbers (or of two lists of them), else None."""
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        gaps = [g for x, y in zip(a, b, strict=True) if (g := _gap(x, y)) is not None]
        return max(gaps) if gaps else None
    numbers = (int, float)
    if isinstance(a, numbers) and isinstance(b, numbers) and not isinstance(a, bool) \
            and not isinstance(b, bool):
        return abs(float(a) - float(b))
    return None
