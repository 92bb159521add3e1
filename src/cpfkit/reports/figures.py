"""Figures of a simulation: the paper's Figs. 4 and 5, the Lyapunov functions and the controls.

Each function takes a :class:`Trajectory` (a
:class:`~cpfkit.simulation.simulate.SimulationResult`, say)
and an optional matplotlib ``Axes`` and returns a :class:`PlotArtists`: the
axes and the artists it drew, by name, so callers and tests can read the
plotted data. Without an ``Axes`` a new :class:`~matplotlib.figure.Figure` is
made without pyplot (no global state); saving it uses the Agg renderer.

=================================  ==============================================
function                           shows
=================================  ==============================================
:func:`plot_paths`                 Fig. 4 left: paths, trajectories, start points,
                                   final poses (equal axes)
:func:`plot_speeds`                Fig. 4 right: v_i(t) and the targets R_i v_L
:func:`plot_coordination_errors`   Fig. 5 left: xi_1 - xi_j, or xi_i - xi_j over
                                   every edge
:func:`plot_path_errors`           Fig. 5 right: y_e,i(t)
:func:`plot_lyapunov`              V_i of (5) and V2_i on a log scale
:func:`plot_controls`              F_i(t) or N_i(t)
:func:`plot_overview`              Figs. 4 and 5 in one 2 x 2 figure
=================================  ==============================================
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Protocol

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.markers import MarkerStyle
from matplotlib.path import Path
from matplotlib.transforms import Affine2D

from cpfkit.limits import MAX_LEGEND_ROBOTS, MAX_POINTS
from cpfkit.symbolic.curve import CurvePath
from cpfkit.symbolic.path import Circle

__all__ = [
    "LOG_FLOOR",
    "LYAPUNOV_CEILING",
    "LYAPUNOV_FLOOR",
    "MAX_LEGEND_ROBOTS",
    "OverviewPlot",
    "PlotArtists",
    "Trajectory",
    "heading_marker",
    "plot_controls",
    "plot_coordination_errors",
    "plot_lyapunov",
    "plot_overview",
    "plot_path_errors",
    "plot_paths",
    "plot_speeds",
    "robot_color",
    "xi_unit",
]


class Trajectory(Protocol):
    """What the figures read from a run.

    :class:`~cpfkit.simulation.simulate.SimulationResult` is one; the figures
    depend on this interface only, so any run with these members can be drawn.
    """

    t: np.ndarray
    dt: float
    crossings: Sequence[Any]

    @property
    def n(self) -> int: ...
    @property
    def scenario(self) -> Any: ...
    @property
    def edges(self) -> tuple[tuple[int, int], ...]: ...
    def series(self, name: str) -> np.ndarray: ...
    def xi_differences(self, pairs: Sequence[tuple[int, int]]
                       ) -> tuple[list[str], np.ndarray]: ...
    def speed_targets(self) -> np.ndarray: ...
    def lyapunov(self) -> Any: ...


#: Colours of matplotlib's default cycle ("C0" to "C9"); robot i has colour i modulo this.
COLOR_CYCLE = 10
#: Points that draw a circular path: one per degree, the last closing the circle.
CIRCLE_POINTS = 361
#: Points that draw a curve over its domain (its knots are added to them).
CURVE_POINTS = 1200
#: Margin drawn beyond the ends of a line path, as a fraction of the drawn length.
LINE_MARGIN = 0.05


@dataclass(frozen=True)
class PlotArtists:
    """What a figure function drew.

    Attributes
    ----------
    axes : Axes
    artists : Mapping[str, Any]
        Read-only, by name: ``"robot 1"``, ``"target 1"``, ``"xi_1-xi_2"``, ...
    """

    axes: Axes
    artists: Mapping[str, Any]

    @property
    def figure(self) -> Figure:
        """The figure of :attr:`axes`."""
        return self.axes.figure  # type: ignore[return-value]

    def __getitem__(self, name: str) -> Any:
        return self.artists[name]


def _axes(ax: Axes | None, size: tuple[float, float] = (6.4, 4.4)) -> Axes:
    if ax is not None:
        return ax
    return Figure(figsize=size, layout="constrained").add_subplot()


def _done(ax: Axes, artists: dict[str, Any]) -> PlotArtists:
    return PlotArtists(ax, MappingProxyType(artists))


def robot_color(i: int) -> str:
    """The colour of robot ``i`` (0-based) in every figure."""
    return f"C{i % COLOR_CYCLE}"


def _label(i: int) -> str | None:
    """Legend label of robot i (0-based); only the first robots of a large fleet get one."""
    return f"robot {i + 1}" if i < MAX_LEGEND_ROBOTS else None


def _stride(result: Trajectory, columns: int) -> int:
    return max(1, -(-result.t.size * max(columns, 1) // MAX_POINTS))


def xi_unit(result: Trajectory) -> str:
    """Unit of the path parameter xi: rad on circles (xi = s/R), m on lines and curves
    (xi = s, or the template's arc length s/scale)."""
    kinds = {isinstance(robot.path, Circle) for robot in result.scenario.robots}
    return "rad" if kinds == {True} else ("m" if kinds == {False} else "rad or m")


#: An arrowhead pointing along +x (a triangle marker has three-fold symmetry and hides its heading).
_ARROWHEAD = Path([(1.0, 0.0), (-0.8, 0.6), (-0.35, 0.0), (-0.8, -0.6), (1.0, 0.0)],
                  [Path.MOVETO, Path.LINETO, Path.LINETO, Path.LINETO, Path.CLOSEPOLY])


def heading_marker(psi: float) -> MarkerStyle:
    """An arrowhead marker that points along the heading ``psi`` [rad] (in equal axes)."""
    return MarkerStyle(_ARROWHEAD, transform=Affine2D().rotate(float(psi)))


def path_points(path: Any, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points ``(x, y)`` [m] of a path at the curve parameters ``tau`` (abscissae s on lines
    and circles)."""
    x, y = path.points(np.asarray(tau, dtype=float))
    return np.asarray(x, dtype=float).ravel(), np.asarray(y, dtype=float).ravel()


def path_span(path: Any, tau: np.ndarray, reach: float = 0.0) -> np.ndarray:
    """Curve parameters at which to draw a curve: its domain, its knots, and an open curve's
    straight continuation as far as the parameters ``tau`` the robots reached."""
    curve = path.curve
    t0, t1 = curve.domain
    inside = curve.samples(CURVE_POINTS)
    if curve.closed:
        return inside
    lo = min(t0, float(np.min(tau)) - reach)
    hi = max(t1, float(np.max(tau)) + reach)
    return np.concatenate([[lo] if lo < t0 else [], inside, [hi] if hi > t1 else []])


def _path_span(path: Any, x: np.ndarray, y: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Parameters at which to draw a path: a whole circle, a curve, or a line beyond the
    robot's reach (``s`` is the robot's curve parameter tau, its abscissa on lines)."""
    if isinstance(path, Circle):
        return np.linspace(0.0, 2 * np.pi * path.radius, CIRCLE_POINTS)
    if isinstance(path, CurvePath):
        return path_span(path, s)
    x0, y0, h0, _ = path.arc()
    along = (x - x0) * np.cos(h0) + (y - y0) * np.sin(h0)
    lo, hi = min(along.min(), s.min()), max(along.max(), s.max())
    margin = LINE_MARGIN * max(hi - lo, 1.0)
    return np.linspace(lo - margin, hi + margin, 2)


def plot_paths(result: Trajectory, ax: Axes | None = None) -> PlotArtists:
    """Fig. 4 (left): the paths, the trajectories, the start points and the final poses.

    The axes are equal (a metre is a metre both ways). Artists: ``"path i"``,
    ``"robot i"`` (the trajectory), ``"start i"``, ``"final i"`` (an
    arrowhead along the final heading psi_i) and ``"formation"`` (the final
    positions joined in label order).

    Examples
    --------
    >>> from cpfkit.simulation.scenario import default_scenario
    >>> from cpfkit.simulation.simulate import simulate
    >>> r = simulate(default_scenario().with_time(duration=1.0), backend="casadi")
    >>> p = plot_paths(r)
    >>> p["robot 1"].get_xydata()[0].tolist(), p.axes.get_aspect()
    ([0.0, -5.0], 1.0)
    """
    artists: dict[str, Any] = {}
    x, y, psi, s = (result.series(k) for k in ("x", "y", "psi", "tau"))
    step = _stride(result, result.n)
    paths = [path_points(robot.path, _path_span(robot.path, x[:, i], y[:, i], s[:, i]))
             for i, robot in enumerate(result.scenario.robots)]
    if ax is None:
        # A figure shaped like the scene, so that equal axes leave little blank space.
        xs = np.concatenate([x.ravel(), *(p[0] for p in paths)])
        ys = np.concatenate([y.ravel(), *(p[1] for p in paths)])
        aspect = (np.ptp(ys) + 1.0) / (np.ptp(xs) + 1.0)
        ax = _axes(None, (8.6, float(np.clip(6.0 * aspect, 2.6, 6.0)) + 0.9))
    for i, (px, py) in enumerate(paths):
        (artists[f"path {i + 1}"],) = ax.plot(px, py, color="0.75", lw=3.0, zorder=1,
                                               label="paths" if i == 0 else None)
    for i in range(result.n):
        (artists[f"robot {i + 1}"],) = ax.plot(x[::step, i], y[::step, i], color=robot_color(i),
                                                lw=1.2, zorder=2, label=_label(i))
    for i in range(result.n):
        color = robot_color(i)
        (artists[f"start {i + 1}"],) = ax.plot(x[0, i], y[0, i], "o", color=color, ms=6,
                                                mfc="white", zorder=3,
                                                label="start" if i == 0 else None)
        (artists[f"final {i + 1}"],) = ax.plot(x[-1, i], y[-1, i], ls="none", color=color,
                                                marker=heading_marker(psi[-1, i]), ms=13,
                                                mec="black", mew=0.6, zorder=4,
                                                label="final pose" if i == 0 else None)
    if result.n > 1:
        (artists["formation"],) = ax.plot(x[-1], y[-1], color="black", lw=0.8, ls=":",
                                          zorder=3, label=f"formation at t = {result.t[-1]:g} s")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"Fig. 4 (left): paths and trajectories, t = 0 to {result.t[-1]:g} s")
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize="small")
    return _done(ax, artists)


def plot_speeds(result: Trajectory, ax: Axes | None = None) -> PlotArtists:
    """Fig. 4 (right): the speeds v_i(t), with the targets R_i v_L (eq. 8) dashed.

    Artists: ``"robot i"`` and ``"target i"``.
    """
    ax = _axes(ax)
    artists: dict[str, Any] = {}
    v = result.series("v")
    targets = result.speed_targets()
    step = _stride(result, result.n)
    for i in range(result.n):
        (artists[f"robot {i + 1}"],) = ax.plot(result.t[::step], v[::step, i],
                                                color=robot_color(i), lw=1.3, label=_label(i))
    for i in range(result.n):
        artists[f"target {i + 1}"] = ax.axhline(
            targets[i], color=robot_color(i), ls="--", lw=0.9,
            label="targets R_i v_L" if i == 0 else None)
    ax.axhline(0.0, color="0.3", lw=0.6)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("v [m/s]")
    ax.set_title(f"Fig. 4 (right): speeds (v_L = {result.scenario.leader_speed:g} "
                 f"{'rad' if xi_unit(result) == 'rad' else 'm'}/s)")
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.legend(loc="best", fontsize="small")
    return _done(ax, artists)


#: Log-scale error plots draw ``|error|`` below this value at it (float64 rounding).
LOG_FLOOR = 1e-16
#: The Lyapunov plot draws V and V2 below this value at it.
LYAPUNOV_FLOOR = 1e-30
#: ... and above this one at it: a diverged run reaches 1e300, where a log axis overflows.
LYAPUNOV_CEILING = 1e100


def _log_floor(values: np.ndarray) -> np.ndarray:
    return np.maximum(np.abs(values), LOG_FLOOR)


def _pair_colors(result: Trajectory) -> dict[frozenset[int], str]:
    """One colour per pair of robots, the same whether it is drawn as ``xi_1 - xi_j`` or as
    an edge, in both panels of Fig. 5 (left)."""
    pairs = {frozenset(p) for p in (*_paper_pairs(result.n), *result.edges)}
    ordered = sorted(pairs, key=lambda p: sorted(p))
    return {p: robot_color(k) for k, p in enumerate(ordered)}


def _paper_pairs(n: int) -> list[tuple[int, int]]:
    return [(1, j) for j in range(2, n + 1)]


def _error_axes(ax: Axes, artists: dict[str, Any], quantity: str, unit: str, log: bool,
                tolerance: float | None) -> None:
    """The axes of an error plot: ``|quantity|`` on a log scale or ``quantity`` about a zero
    line, the settling tolerance when given, the time axis, the grid and the legend."""
    if log:
        ax.set_yscale("log")
    else:
        ax.axhline(0.0, color="0.3", lw=0.6)
    if tolerance is not None:
        artists["tolerance"] = ax.axhline(tolerance, color="0.4", ls=":", lw=1.0,
                                          label=f"tolerance {tolerance:g}")
    ax.set_ylabel(f"|{quantity}| [{unit}]" if log else f"{quantity} [{unit}]")
    ax.set_xlabel("t [s]")
    ax.grid(True, lw=0.4, alpha=0.5)
    if artists:
        ax.legend(loc="best", fontsize="small")


def plot_coordination_errors(result: Trajectory, ax: Axes | None = None, *,
                             edges: bool = False, log: bool = False,
                             tolerance: float | None = None) -> PlotArtists:
    """Fig. 5 (left): the coordination errors.

    Parameters
    ----------
    result : Trajectory
    ax : Axes, optional
    edges : bool
        False: ``xi_1 - xi_j`` for j = 2..n, as in the paper. True:
        ``xi_i - xi_j`` over every edge ``[i, j]`` of the graph.
    log : bool
        Plot ``|error|`` on a log scale (shows decay to rounding, or growth);
        values below :data:`LOG_FLOOR` are drawn at it.
    tolerance : float, optional
        Draw the settling tolerance as a horizontal line.

    Returns
    -------
    PlotArtists
        One line per error, named ``"xi_i-xi_j"``.
    """
    ax = _axes(ax)
    pairs = list(result.edges) if edges else _paper_pairs(result.n)
    colors = _pair_colors(result)
    names, values = result.xi_differences(pairs)
    step = _stride(result, len(pairs))
    artists: dict[str, Any] = {}
    for k, (name, pair) in enumerate(zip(names, pairs, strict=True)):
        column = values[::step, k]
        (artists[name],) = ax.plot(result.t[::step], _log_floor(column) if log else column,
                                   lw=1.2, color=colors[frozenset(pair)],
                                   label=name if k < MAX_LEGEND_ROBOTS else None)
    unit = xi_unit(result)
    what = "xi_i - xi_j over the edges [i, j]" if edges else "xi_1 - xi_j"
    _error_axes(ax, artists, what, unit, log, tolerance)
    ax.set_title("Fig. 5 (left): coordination errors" + (" over every edge" if edges else ""))
    return _done(ax, artists)


def plot_path_errors(result: Trajectory, ax: Axes | None = None, *, log: bool = False,
                     tolerance: float | None = None) -> PlotArtists:
    """Fig. 5 (right): the path-following errors y_e,i(t) (``|y_e,i|`` with ``log``, drawn
    at :data:`LOG_FLOOR` below it).

    Artists: ``"robot i"`` and, with ``tolerance``, ``"tolerance"``.
    """
    ax = _axes(ax)
    y_e = result.series("y_e")
    step = _stride(result, result.n)
    artists: dict[str, Any] = {}
    for i in range(result.n):
        values = y_e[::step, i]
        (artists[f"robot {i + 1}"],) = ax.plot(result.t[::step],
                                                _log_floor(values) if log else values,
                                                color=robot_color(i), lw=1.2,
                                                label=_label(i))
    _error_axes(ax, artists, "y_e", "m", log, tolerance)
    ax.set_title("Fig. 5 (right): path-following errors y_e")
    return _done(ax, artists)


def _mark_crossings(ax: Axes, result: Trajectory, artists: dict[str, Any]) -> None:
    for k, c in enumerate(result.crossings):
        artists[f"crossing {k + 1}"] = ax.axvline(
            c.time, color=robot_color(c.robot - 1), ls=":", lw=1.0,
            label="v = 0 (sign(v) changes)" if k == 0 else None)


def plot_lyapunov(result: Trajectory, ax: Axes | None = None) -> PlotArtists:
    """V_i of eq. (5) (solid) and V2_i = V_i + (r_i - phi_i)^2/2 (dashed) on a log scale.

    (6) makes V2 non-increasing while sign(v) is constant; the crossings of
    v = 0 are drawn as dotted vertical lines, since there sigma jumps and so
    do V and V2. Values below :data:`LYAPUNOV_FLOOR` are drawn at it, and values above
    :data:`LYAPUNOV_CEILING` (a run that diverged) at that. Artists: ``"V i"``,
    ``"V2 i"`` and ``"crossing k"``.
    """
    ax = _axes(ax)
    series = result.lyapunov()
    step = _stride(result, 2 * result.n)
    artists: dict[str, Any] = {}
    floor, ceiling = LYAPUNOV_FLOOR, LYAPUNOV_CEILING
    for i in range(result.n):
        color = robot_color(i)
        (artists[f"V {i + 1}"],) = ax.plot(result.t[::step],
                                            np.clip(series.V[::step, i], floor, ceiling),
                                            color=color, lw=1.2,
                                            label=f"V_{i + 1} (5)" if i < MAX_LEGEND_ROBOTS
                                            else None)
        (artists[f"V2 {i + 1}"],) = ax.plot(result.t[::step],
                                             np.clip(series.V2[::step, i], floor, ceiling),
                                             color=color, lw=1.0, ls="--",
                                             label=f"V2_{i + 1}" if i < MAX_LEGEND_ROBOTS
                                             else None)
    _mark_crossings(ax, result, artists)
    ax.set_yscale("log")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("V [m^2, rad^2], V2 (+ (rad/s)^2)")
    ax.set_title("Lyapunov functions V (5) and V2 = V + (r - phi)^2/2")
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.legend(loc="best", fontsize="small", ncols=2)
    return _done(ax, artists)


_CONTROL_LABELS = {"F": ("F [N]", "force F_i = v_i' (m = 1 kg)"),
                   "N": ("N [N m]", "torque N_i = r_i' (I = 1 kg m^2)")}


def plot_controls(result: Trajectory, ax: Axes | None = None, *,
                  control: str = "F") -> PlotArtists:
    """The force F_i(t) (``control="F"``) or the torque N_i(t) (``control="N"``).

    Artists: ``"robot i"``.
    """
    if control not in _CONTROL_LABELS:
        raise ValueError(f"control must be 'F' or 'N', got {control!r}")
    ax = _axes(ax)
    values = result.series(control)
    step = _stride(result, result.n)
    artists: dict[str, Any] = {}
    for i in range(result.n):
        (artists[f"robot {i + 1}"],) = ax.plot(result.t[::step], values[::step, i],
                                                color=robot_color(i), lw=1.1,
                                                label=_label(i))
    ax.axhline(0.0, color="0.3", lw=0.6)
    unit, what = _CONTROL_LABELS[control]
    ax.set_xlabel("t [s]")
    ax.set_ylabel(unit)
    ax.set_title(f"Controls: {what}")
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.legend(loc="best", fontsize="small")
    return _done(ax, artists)


@dataclass(frozen=True)
class OverviewPlot:
    """Figs. 4 and 5 in one figure (:func:`plot_overview`)."""

    figure: Figure
    paths: PlotArtists
    speeds: PlotArtists
    coordination: PlotArtists
    path_errors: PlotArtists


def plot_overview(result: Trajectory,
                  axes: Sequence[Axes] | None = None) -> OverviewPlot:
    """Figs. 4 and 5 of the paper in a 2 x 2 figure (or in the four ``axes`` given)."""
    if axes is None:
        figure = Figure(figsize=(12, 9), layout="constrained")
        axes = figure.subplots(2, 2).ravel().tolist()
    if len(axes) != 4:
        raise ValueError(f"plot_overview needs 4 axes, got {len(axes)}")
    return OverviewPlot(axes[0].figure,  # type: ignore[arg-type]
                        plot_paths(result, axes[0]), plot_speeds(result, axes[1]),
                        plot_coordination_errors(result, axes[2]),
                        plot_path_errors(result, axes[3]))
