"""The figure of the convergence rates: each error's tail, its fit and the predicted slope."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure

from cpfkit.reports.figures import LOG_FLOOR, MAX_LEGEND_ROBOTS, robot_color
from cpfkit.simulation.rates import RateComparison, RateRow, coordination_error, path_errors
from cpfkit.simulation.simulate import SimulationResult

__all__ = ["plot_rates"]

#: Points drawn per curve at most (the tails are smooth; the run has 20,000 steps).
CURVE_POINTS = 4000
#: The fitted and predicted lines are drawn this many times above the error, beside it.
OFFSET = 30.0


def _slopes(ax: Any, row: RateRow, color: str) -> None:
    """Over the tail window, :data:`OFFSET` times above the error: the fitted line (dashed)
    and the predicted slope (dotted) from the same start."""
    f = row.fitted
    if f.rate is None or f.window is None or f.start_level is None:
        return
    t0, t1 = f.window
    span = np.linspace(t0, t1, 50)
    level = OFFSET * f.start_level
    ax.plot(span, level * np.exp(-f.rate * (span - t0)), color="k", lw=1.3, ls="--")
    if row.predicted is not None:
        ax.plot(span, level * np.exp(-row.predicted.rate * (span - t0)), color=color,
                lw=2.4, ls=":")


def _label(row: RateRow) -> str:
    predicted = "-" if row.predicted is None else f"{row.predicted.rate:.3g}"
    fitted = "-" if row.fitted.rate is None else f"{row.fitted.rate:.3g}"
    return f"{row.error.replace('path following, ', '')}: predicted {predicted}, fitted {fitted}"


def plot_rates(sim: SimulationResult, comparison: RateComparison,
               figure: Figure | None = None) -> Figure:
    """Two log-scale panels: each robot's path-following error, and the coordination error.

    Each error is drawn as measured (from where the run settles, values below
    :data:`~cpfkit.reports.figures.LOG_FLOOR` at it); over its tail window, :data:`OFFSET`
    times above it, the fitted exponential (black, dashed) and the predicted rate's slope
    from the same start (the error's colour, dotted). The legend gives both rates [1/s].
    """
    figure = figure or Figure(figsize=(7.2, 7.0), layout="constrained")
    top, bottom = figure.subplots(2, 1, sharex=True)
    step = max(1, sim.t.size // CURVE_POINTS)
    t = sim.t[::step]
    rows = comparison.rows
    for i, error in enumerate(path_errors(sim)):
        color = robot_color(i)
        top.semilogy(t, np.maximum(error.values[::step], LOG_FLOOR), color=color, lw=1.1,
                     label=_label(rows[i]) if i < MAX_LEGEND_ROBOTS else None)
        _slopes(top, rows[i], color)
    coordination = coordination_error(sim)
    bottom.semilogy(t, np.maximum(coordination.values[::step], LOG_FLOOR), color="C7", lw=1.1,
                    label=_label(rows[-1]))
    _slopes(bottom, rows[-1], "C7")
    for ax, what in ((top, "path following |(x_e, y_e, psi_e)|"),
                     (bottom, "coordination |(eta, xi_i - xi_j over the edges)|")):
        ax.plot([], [], color="k", ls="--", label=f"fitted over the tail (x{OFFSET:g})")
        ax.plot([], [], color="0.4", ls=":", lw=2.4, label=f"predicted slope (x{OFFSET:g})")
        ax.set_ylabel(f"{what}\n(m, rad, m/s; from the settled state)", fontsize=8)
        ax.grid(True, which="major", alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    top.set_title("Convergence rates [1/s]: the errors, their fitted tails and the predicted "
                  "slopes", fontsize=9)
    bottom.set_xlabel("t [s]")
    return figure
