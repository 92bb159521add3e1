"""Numeric inputs of a digraph: labels, edge weights and matrix entries.

Each value is checked (finite, real, not a bool) and kept both as a float and,
when the input was exact (integers, decimals, fractions, ``"p/q"`` strings),
as an exact :class:`~fractions.Fraction`, so the exact certificate sees what
the user wrote.
"""

from __future__ import annotations

from collections.abc import Sequence
from decimal import Decimal
from fractions import Fraction
from numbers import Integral, Rational, Real
from typing import Any

import numpy as np
import sympy as sp

from cpfkit._validate import exact_number, parse_number, shown
from cpfkit.errors import GraphError
from cpfkit.limits import MAX_VEHICLES

__all__ = ["label", "matrix_entries", "show_entry", "weight_values"]


def _is_exact(value: object) -> bool:
    return (isinstance(value, Rational | Decimal) and not isinstance(value, bool)
            and not isinstance(value, np.floating))


def label(name: str, value: object) -> int:
    """An integer vehicle label, at most :data:`~cpfkit.limits.MAX_VEHICLES` in magnitude.

    Bools and floats are rejected; labels below 1 are reported by the digraph (out of range 1..n).
    """
    if isinstance(value, bool) or not isinstance(value, Integral):
        raise GraphError(f"{name} labels must be integers, got {shown(value)}")
    if abs(int(value)) > MAX_VEHICLES:
        raise GraphError(f"{name} label must be in 1..{MAX_VEHICLES} (limits.MAX_VEHICLES), "
                         f"got {shown(value)}")
    return int(value)


def weight_values(raw: list[Any], pairs: np.ndarray
                  ) -> tuple[np.ndarray, tuple[Fraction, ...] | None]:
    """Float weights and, when every input was exact, the exact ones (``graph.edges[k]`` names)."""
    exact_input = all(_is_exact(w) or isinstance(w, str) for w in raw)
    exact: list[Fraction] = []
    for k, w in enumerate(raw):
        name = f"graph.edges[{k}] weight"
        if isinstance(w, str):
            value = parse_number(name, w, GraphError)
        else:
            value = exact_number(name, w, GraphError)
        if value <= 0:
            raise GraphError(f"{name} of edge {pairs[k].tolist()} must be > 0 (negative weights "
                             f"are rejected), got {shown(w)}")
        exact.append(value)
    values = np.array([_to_float(w) for w in exact], dtype=np.float64)
    return values, (tuple(exact) if exact_input else None)


def _to_float(value: Fraction) -> float:
    try:
        return float(value)
    except OverflowError:
        return float("inf") if value > 0 else float("-inf")


def show_entry(values: np.ndarray, exact: list[list[Fraction]] | None, r: int, c: int) -> str:
    """Entry ``(r, c)`` as written: the exact value when there is one."""
    if exact is not None:
        return str(exact[r][c])
    return repr(float(values[r, c]))


def matrix_entries(name: str, matrix: Any) -> tuple[np.ndarray, list[list[Fraction]] | None]:
    """Return (float values, exact entries or None) of a square, finite matrix."""
    if isinstance(matrix, sp.MatrixBase):
        matrix = matrix.tolist()
    if isinstance(matrix, np.ndarray) and np.issubdtype(matrix.dtype, np.number) \
            and not np.issubdtype(matrix.dtype, np.complexfloating):
        if matrix.ndim != 2 or matrix.shape[0] != matrix.shape[1]:
            raise GraphError(f"{name} must be a square matrix, got shape {matrix.shape}")
        if matrix.shape[0] == 0:
            raise GraphError(f"{name} is 0 x 0: empty graph")
        if np.issubdtype(matrix.dtype, np.integer):
            rows = [[Fraction(int(x)) for x in row] for row in matrix.tolist()]
            return np.array(matrix, dtype=np.float64), rows
        values = np.array(matrix, dtype=np.float64)
        bad = np.argwhere(~np.isfinite(values))
        if bad.size:
            r, c = (int(x) for x in bad[0])
            raise GraphError(f"{name} entry ({r + 1}, {c + 1}) must be finite, "
                             f"got {float(values[r, c])!r}")
        return values, None
    if isinstance(matrix, str | bytes) or not isinstance(matrix, Sequence | np.ndarray):
        raise GraphError(f"{name} must be a square matrix (list of rows), got {shown(matrix)}")
    rows_in = list(matrix)
    n = len(rows_in)
    if n == 0:
        raise GraphError(f"{name} is 0 x 0: empty graph")
    if n > MAX_VEHICLES:
        raise GraphError(f"{name} must have at most {MAX_VEHICLES} rows (limits.MAX_VEHICLES), "
                         f"got {n}")
    for r, row in enumerate(rows_in):
        if isinstance(row, str | bytes) or not isinstance(row, Sequence | np.ndarray):
            raise GraphError(f"{name} row {r + 1} must be a list of numbers, got {shown(row)}")
        if len(row) != n:
            raise GraphError(f"{name} must be a square matrix: {n} rows but row {r + 1} has "
                             f"length {len(row)}")
    entries = [list(row) for row in rows_in]
    for r, row in enumerate(entries):
        for c, x in enumerate(row):
            if isinstance(x, bool) or not isinstance(x, Real | Decimal):
                raise GraphError(f"{name} entry ({r + 1}, {c + 1}) must be a finite real number, "
                                 f"got {shown(x)}")
    exact_input = all(_is_exact(x) for row in entries for x in row)
    exact_rows: list[list[Fraction]] = []
    for r, row in enumerate(entries):
        exact_rows.append([exact_number(f"{name} entry ({r + 1}, {c + 1})", x, GraphError)
                           for c, x in enumerate(row)])
    values = np.array([[_to_float(x) for x in row] for row in exact_rows], dtype=np.float64)
    bad = np.argwhere(~np.isfinite(values))
    if bad.size:
        r, c = (int(x) for x in bad[0])
        raise GraphError(f"{name} entry ({r + 1}, {c + 1}) must be finite in float64, "
                         f"got {shown(entries[r][c])}")
    return values, (exact_rows if exact_input else None)
