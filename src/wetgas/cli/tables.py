"""Tables that fit the terminal: columns wrapped to a width, or one record per row."""

from __future__ import annotations

import textwrap

import numpy as np

from wetgas.io.text import cell as text_cell

#: Below this width a table becomes a list of records (one field per line).
MIN_TABLE_WIDTH = 60


def cell(v, digits: int = 6) -> str:
    """A table cell: numbers to ``digits`` significant digits, mappings as ``k: v``.

    Tables are for reading; ``--json`` carries every digit.
    """
    if isinstance(v, dict):
        return ", ".join(f"{k}: {cell(x, 4)}" for k, x in v.items())
    if isinstance(v, list | tuple | np.ndarray):
        return "[" + ", ".join(cell(x, digits) for x in v) + "]"
    return text_cell(v, digits)


def _wrap(text: str, width: int) -> list[str]:
    return textwrap.wrap(text, width, break_long_words=True, break_on_hyphens=False) or [""]


def _shrink(widths: list[int], cols: list[int], total: int, floor: int) -> None:
    """Narrow ``cols`` in proportion to their widths, none below ``floor``."""
    while sum(widths) > total:
        wide = [i for i in cols if widths[i] > floor]
        if not wide:
            return
        excess = sum(widths) - total
        share = sum(widths[i] for i in wide)
        for i in wide:
            widths[i] = max(floor, widths[i] - max(1, round(excess * widths[i] / share)))


def _widths(natural: list[int], total: int, order: list[int]) -> list[int]:
    """Column widths summing to at most ``total``: the columns in ``order`` (prose) give
    up room first, each down to 24 characters; then the others down to 16; then all of
    them in proportion, none below 8."""
    widths = list(natural)
    for i in order:
        excess = sum(widths) - total
        if excess > 0:
            widths[i] = max(min(widths[i], 24), widths[i] - excess)
    _shrink(widths, [i for i in range(len(widths)) if i not in order], total, 16)
    _shrink(widths, list(range(len(widths))), total, 8)
    return widths


def fitted_table(rows: list[dict], columns: list[str], width: int,
                 wrap_first: tuple[str, ...] = ()) -> str:
    """A fixed-width text table no wider than ``width`` characters.

    Cells longer than their column are wrapped onto further lines of the same row; below
    :data:`MIN_TABLE_WIDTH` each row is printed as ``column: value`` lines instead.

    Parameters
    ----------
    rows : list of dict
    columns : list of str
        Keys of ``rows``, in order.
    width : int
        Terminal columns.
    wrap_first : tuple of str
        Columns of prose, narrowed (and wrapped) before the others.

    Returns
    -------
    str
    """
    if not rows:
        return "(empty)"
    cells = [[cell(r.get(c)) for c in columns] for r in rows]
    if width < MIN_TABLE_WIDTH:
        key = max(len(c) for c in columns)
        out = []
        for row in cells:
            for c, v in zip(columns, row, strict=True):
                lines = _wrap(v, max(10, width - key - 2))
                out.append(f"{c.ljust(key)}  {lines[0]}")
                out += [" " * (key + 2) + ln for ln in lines[1:]]
            out.append("")
        return "\n".join(out).rstrip("\n")
    natural = [max(len(c), *(len(row[i]) for row in cells)) for i, c in enumerate(columns)]
    order = [columns.index(c) for c in wrap_first]
    widths = _widths(natural, width - 2 * (len(columns) - 1), order)
    head = "  ".join(c[:w].ljust(w) for c, w in zip(columns, widths, strict=True))
    out = [head.rstrip(), "  ".join("-" * w for w in widths)]
    for row in cells:
        wrapped = [_wrap(v, w) for v, w in zip(row, widths, strict=True)]
        for k in range(max(len(x) for x in wrapped)):
            line = "  ".join((x[k] if k < len(x) else "").ljust(w)
                             for x, w in zip(wrapped, widths, strict=True))
            out.append(line.rstrip())
    return "\n".join(out)
