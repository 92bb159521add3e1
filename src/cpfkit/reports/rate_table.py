"""The table of predicted against fitted rates that ``cpfkit design`` and ``cpfkit run`` show."""

from __future__ import annotations

import math

from cpfkit.simulation.rates import AGREEMENT, RateComparison

__all__ = ["RATE_HEADER", "rate_table"]

RATE_HEADER = ("error", "predicted 1/s", "fitted 1/s", "difference", "tail window s",
               "agreement")


def _g(x: float | None) -> str:
    return "-" if x is None or math.isinf(x) else f"{x:.4g}"


def rate_table(comparison: RateComparison) -> tuple[list[str], list[list[str]], list[str]]:
    """Header, rows and notes of the predicted-against-fitted table.

    Columns: the error, the predicted rate, the fitted one, their difference, the
    fitted window and whether the linearisation governs the tail (with the reason
    as a numbered note when not).
    """
    header = list(RATE_HEADER)
    rows, notes = [], []
    for row in comparison.rows:
        rel = row.relative
        if row.agree is None:
            note = row.note or row.fitted.reason
            if note not in notes:  # one number per reason
                notes.append(note)
            verdict = f"not asked [{notes.index(note) + 1}]"
        else:
            verdict = f"{'yes' if row.agree else 'NO'} (within {100 * AGREEMENT:g} %)"
        window = ("-" if row.fitted.window is None
                  else f"{row.fitted.window[0]:.1f}-{row.fitted.window[1]:.1f}")
        rows.append([row.error, _g(None if row.predicted is None else row.predicted.rate),
                     _g(row.fitted.rate), "-" if rel is None else f"{100 * rel:+.1f} %",
                     window, verdict])
    return header, rows, notes


