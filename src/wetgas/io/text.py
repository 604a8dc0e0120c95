"""Text output: JSON that scripts can trust (NaN and inf as null, numpy as Python), and plain
tables.  Used by the CLI and by `reproduce`."""

from __future__ import annotations

import json
import math

import numpy as np


def to_jsonable(obj):
    """Convert numpy scalars/arrays recursively; non-finite floats become null."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.bool_ | bool):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating | float):
        x = float(obj)
        return x if math.isfinite(x) else None
    return obj


def dumps(obj) -> str:
    """Indented JSON of ``obj`` (through :func:`to_jsonable`; never NaN or inf)."""
    return json.dumps(to_jsonable(obj), indent=2, allow_nan=False)


def table(rows: list[dict], columns: list[str] | None = None) -> str:
    """A plain fixed-width text table."""
    if not rows:
        return "(empty)"
    columns = columns or list(rows[0])
    cells = [[cell(r.get(c)) for c in columns] for r in rows]
    widths = [max(len(c), *(len(row[i]) for row in cells)) for i, c in enumerate(columns)]
    line = "  ".join(c.ljust(w) for c, w in zip(columns, widths, strict=True))
    sep = "  ".join("-" * w for w in widths)
    body = ["  ".join(v.ljust(w) for v, w in zip(row, widths, strict=True)) for row in cells]
    return "\n".join([line, sep, *body])


def key_values(d: dict) -> str:
    """One ``key  value`` line per entry, keys padded to one width, values by :func:`cell`."""
    width = max(len(k) for k in d)
    return "\n".join(f"{k.ljust(width)}  {cell(v)}" for k, v in d.items())


def cell(v, digits: int = 10) -> str:
    """A value as a table shows it: numbers to ``digits`` significant digits, ``-`` for
    None, yes/NO for booleans, sequences in brackets."""
    if v is None:
        return "-"
    if isinstance(v, bool | np.bool_):
        return "yes" if v else "NO"
    if isinstance(v, float | np.floating):
        return f"{float(v):.{digits}g}"
    if isinstance(v, list | tuple | np.ndarray):
        return "[" + ", ".join(cell(x, digits) for x in v) + "]"
    return str(v)
