"""Plot of an eigen report: the eigenvalues in the complex plane and the abscissa against b.

The figure is a :class:`matplotlib.figure.Figure` built without pyplot (no
global state); saving it to PNG uses the Agg renderer. The function returns
the artists so callers and tests can read the plotted data.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import PathCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from cpfkit.coordination.condition17 import Condition17, abscissa_sweep

__all__ = ["EigenData", "EigenPlot", "b_sweep_values", "plot_eigen_report"]


class EigenData(Protocol):
    """What the plot reads from an eigen report.

    :class:`~cpfkit.coordination.analysis.EigenReport` is one; the plot depends
    on this interface only.
    """

    gains: Any
    laplacian_eigenvalues: np.ndarray
    closed_loop_eigenvalues: np.ndarray
    condition17: Condition17
    spectral_abscissa: float

    @property
    def l11_eigenvalues(self) -> np.ndarray: ...


@dataclass(frozen=True)
class EigenPlot:
    """The figure and the artists of :func:`plot_eigen_report`.

    Attributes
    ----------
    figure : Figure
    plane : Axes
        Left: the complex plane.
    sweep : Axes
        Right: spectral abscissa of A_cl against b (log scale).
    laplacian : PathCollection
        The Laplacian eigenvalues (offsets are ``(Re, Im)``).
    closed_loop : PathCollection
        The eigenvalues of A_cl.
    abscissa : Line2D
        ``(b, max Re lambda)`` for the swept b.
    b_max : Line2D or None
        The vertical line at b_max (None when b_max is infinite).
    current : Line2D
        The point ``(b, spectral abscissa)`` of the report's gains.
    """

    figure: Figure
    plane: Axes
    sweep: Axes
    laplacian: PathCollection
    closed_loop: PathCollection
    abscissa: Line2D
    b_max: Line2D | None
    current: Line2D


#: Swept b values of the abscissa plot (a smooth curve over three decades).
SWEEP_POINTS = 200
#: The sweep starts this factor below min(b, b_max), two decades on the stable side ...
SWEEP_BELOW = 100
#: ... and ends this factor above max(b, b_max), one decade past the boundary of (17).
SWEEP_ABOVE = 10


def b_sweep_values(report: EigenData, num: int = SWEEP_POINTS) -> np.ndarray:
    """Log-spaced b from ``b_max / 100`` to ``10 b_max`` (or around b when b_max is infinite).

    The factors are :data:`SWEEP_BELOW` and :data:`SWEEP_ABOVE` (``b / 100`` to
    ``100 b`` without b_max). The report's b and b_max are included exactly.
    """
    b = report.gains.b
    b_max = report.condition17.b_max
    if math.isfinite(b_max) and b_max > 0:
        lo, hi = min(b, b_max) / SWEEP_BELOW, max(b, b_max) * SWEEP_ABOVE
    else:
        lo, hi = b / SWEEP_BELOW, b * SWEEP_BELOW
    values = np.geomspace(lo, hi, num)
    extra = [b] + ([b_max] if math.isfinite(b_max) and b_max > 0 else [])
    return np.unique(np.concatenate([values, extra]))


def plot_eigen_report(report: EigenData, num: int = SWEEP_POINTS,
                      figure: Figure | None = None) -> EigenPlot:
    """Draw the eigenvalues of L and A_cl and the spectral abscissa of A_cl against b.

    Parameters
    ----------
    report : EigenData
    num : int, optional
        Number of swept b values.
    figure : Figure, optional
        Figure to draw into (a new 11 x 5 in figure by default).

    Returns
    -------
    EigenPlot

    Examples
    --------
    >>> from cpfkit.coordination import eigen_report
    >>> from cpfkit.graph import Digraph
    >>> p = plot_eigen_report(eigen_report(Digraph.from_edges([[1, 2], [2, 3], [3, 1]]), 2, 1))
    >>> p.laplacian.get_offsets().shape, float(p.b_max.get_xdata()[0])
    ((3, 2), 8.0)
    """
    fig = figure or Figure(figsize=(11, 5.0), layout="constrained")
    plane, sweep = fig.subplots(1, 2)
    lap = report.laplacian_eigenvalues
    acl = report.closed_loop_eigenvalues
    laplacian = plane.scatter(lap.real, lap.imag, marker="o", facecolors="none",
                              edgecolors="tab:blue", label="sigma(L)")
    closed = plane.scatter(acl.real, acl.imag, marker="x", color="tab:red",
                           label="sigma(A_cl)")
    plane.axvline(0.0, color="0.4", lw=0.8)
    plane.axhline(0.0, color="0.8", lw=0.6)
    plane.set_xlabel("Re")
    plane.set_ylabel("Im")
    plane.set_aspect("equal", adjustable="datalim")
    plane.margins(0.15)
    plane.grid(True, lw=0.4, alpha=0.5)
    plane.set_title(f"eigenvalues (a = {report.gains.a:g}, b = {report.gains.b:g})")
    plane.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncols=2)

    b_values = b_sweep_values(report, num)
    values = abscissa_sweep(report.l11_eigenvalues, report.gains.a, b_values)
    (abscissa,) = sweep.plot(b_values, values, color="tab:red", label="max Re lambda(A_cl)")
    sweep.axhline(0.0, color="0.4", lw=0.8)
    b_line = None
    if math.isfinite(report.condition17.b_max) and report.condition17.b_max > 0:
        b_line = sweep.axvline(report.condition17.b_max, color="tab:green", ls="--",
                               label=f"b_max = {report.condition17.b_max:.4g}")
    (current,) = sweep.plot([report.gains.b], [report.spectral_abscissa], "ko",
                            label=f"b = {report.gains.b:g}")
    sweep.set_xscale("log")
    sweep.set_xlabel("b")
    sweep.set_ylabel("spectral abscissa max Re lambda [1/s]")
    sweep.grid(True, lw=0.4, alpha=0.5)
    sweep.set_title(f"spectral abscissa of A_cl against b (a = {report.gains.a:g})")
    sweep.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncols=3)
    return EigenPlot(fig, plane, sweep, laplacian, closed, abscissa, b_line, current)
