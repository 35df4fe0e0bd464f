"""Text laid out for people: aligned columns."""

from __future__ import annotations


def columns(rows: list[list[str]], right: set[int] = frozenset()) -> list[str]:
    """Rows of cells as aligned text: each column as wide as its widest cell.

    Parameters:
        rows: the rows, each a list of cells.
        right: the indices of the columns to right-align (default: none).

    Returns:
        One line per row, trailing spaces stripped.
    """
    widths = [max(len(cell) for cell in column) for column in zip(*rows)]
    return [
        "  ".join(
            (f"{cell:>{w}s}" if k in right else f"{cell:{w}s}")
            for k, (cell, w) in enumerate(zip(row, widths))
        ).rstrip()
        for row in rows
    ]
