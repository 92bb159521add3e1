"""Figures of a Monte Carlo campaign: where the runs started, how long they took to settle.

* :func:`plot_starts` - every robot's start position, coloured by its run's
  settling time, over the paths (equal axes);
* :func:`plot_settling_histogram` - the settling times of the runs;
* :func:`campaign_figures` - both, and the overview (Figs. 4-5) and the
  Lyapunov functions of the worst run (replayed).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib import colormaps
from matplotlib.colors import Normalize
from matplotlib.figure import Figure

from cpfkit.reports.figures import (
    CIRCLE_POINTS,
    path_points,
    path_span,
    plot_lyapunov,
    plot_overview,
    robot_color,
)
from cpfkit.reports.run_report import ReportFigure
from cpfkit.simulation.campaign import CampaignResult
from cpfkit.simulation.simulate import SimulationResult
from cpfkit.symbolic.curve import CurvePath
from cpfkit.symbolic.path import Circle

__all__ = ["campaign_figures", "plot_settling_histogram", "plot_starts", "replay_figures"]

_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")
#: Points of a drawn line path beyond the start region [m].
_LINE_REACH = 20.0


def _path_xy(path: Any, reach: float) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(path, Circle):
        s = np.linspace(0.0, 2 * np.pi * path.radius, CIRCLE_POINTS)
    elif isinstance(path, CurvePath):
        s = path_span(path, np.array([path.parameter_at(0.0)]), reach)
    else:
        s = np.linspace(-reach, reach, 2)
    return path_points(path, s)


def plot_starts(result: CampaignResult) -> Figure:
    """The start position of every robot of every run, coloured by the run's settling time."""
    figure = Figure(figsize=(8.4, 6.6), layout="constrained")
    ax = figure.subplots()
    scenario = result.scenario
    spec = scenario.campaign
    reach = spec.distance + max(abs(spec.abscissa[0]), abs(spec.abscissa[1])) + 5.0
    for i, robot in enumerate(scenario.robots):
        px, py = _path_xy(robot.path, reach)
        ax.plot(px, py, color=robot_color(i), lw=2.0, zorder=1, label=f"path {i + 1}")
    settle = np.array([np.nan if r.settling_time is None else r.settling_time
                       for r in result.records])
    starts = np.array([d.initial for d in result.draws])  # (runs, n, 6)
    finite = settle[np.isfinite(settle)]
    norm = Normalize(vmin=float(finite.min()) if finite.size else 0.0,
                     vmax=float(finite.max()) if finite.size else 1.0)
    cmap = colormaps["viridis"]
    mappable = None
    for i in range(scenario.n):
        marker = _MARKERS[i % len(_MARKERS)]
        ok = np.isfinite(settle)
        mappable = ax.scatter(starts[ok, i, 0], starts[ok, i, 1], c=settle[ok], cmap=cmap,
                              norm=norm, s=10, marker=marker, linewidths=0, zorder=2,
                              label=f"robot {i + 1} start")
        if (~ok).any():
            ax.scatter(starts[~ok, i, 0], starts[~ok, i, 1], c="red", s=22, marker="x",
                       zorder=3, label="not settled" if i == 0 else None)
    if mappable is not None:
        bar = figure.colorbar(mappable, ax=ax, shrink=0.85)
        bar.set_label("settling time of the run [s]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"Start positions of {result.runs} runs (within {spec.distance:g} m of the "
                 f"path point at the drawn s)")
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.legend(loc="upper left", fontsize="small", markerscale=1.5)
    return figure


def plot_settling_histogram(result: CampaignResult) -> Figure:
    """Histogram of the settling times, with the latest time that still leaves the hold."""
    figure = Figure(figsize=(7.6, 4.4), layout="constrained")
    ax = figure.subplots()
    spec = result.scenario.campaign
    settled = np.array([r.settling_time for r in result.records if r.settling_time is not None])
    never = result.runs - settled.size
    if settled.size:
        ax.hist(settled, bins=min(60, max(10, settled.size // 20)), color="tab:blue",
                alpha=0.85, label=f"{settled.size} runs settled")
    deadline = result.scenario.duration - spec.hold_for(result.scenario.duration)
    ax.axvline(deadline, color="tab:red", ls="--", lw=1.2,
               label=f"horizon - hold = {deadline:g} s (settling later: not converged)")
    if never:
        ax.plot([], [], " ", label=f"{never} runs never settled")
    if not settled.size:
        ax.text(0.5, 0.5, "no run settled within the horizon", transform=ax.transAxes,
                ha="center", va="center", color="0.3")
    ax.set_xlim(0.0, result.scenario.duration)
    ax.set_ylim(0.0, None if settled.size else 1.0)
    ax.set_xlabel("settling time [s] (every error below "
                  f"{spec.tolerance:g} from then on)")
    ax.set_ylabel("runs")
    ax.set_title(f"Settling times of {result.runs} runs")
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.legend(fontsize="small")
    return figure


def replay_figures(simulation: SimulationResult, run: int) -> list[ReportFigure]:
    """The overview (Figs. 4-5) and V, V2 of one replayed run."""
    overview = plot_overview(simulation).figure
    overview.suptitle(f"Run {run}")
    lyap = plot_lyapunov(simulation).figure
    return [ReportFigure(f"run{run}_overview", overview,
                         f"Run {run}: paths and trajectories (equal axes), speeds, "
                         f"coordination errors and path errors (Figs. 4-5)."),
            ReportFigure(f"run{run}_lyapunov", lyap,
                         f"Run {run}: V (5) and V2 of each robot.")]


def campaign_figures(result: CampaignResult, worst: SimulationResult | None,
                     worst_run: int | None) -> list[ReportFigure]:
    """The campaign's figures: starts, settling histogram and the worst run's."""
    out = [ReportFigure("starts", plot_starts(result),
                        "Start positions, coloured by settling time; red crosses: runs that "
                        "never settled."),
           ReportFigure("settling_histogram", plot_settling_histogram(result),
                        "Settling times of the runs.")]
    if worst is not None and worst_run is not None:
        out += [ReportFigure(f"worst_{f.name}", f.figure, f"Worst run. {f.caption}")
                for f in replay_figures(worst, worst_run)]
    return out
