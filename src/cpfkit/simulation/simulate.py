"""Fixed-step RK4 simulation of a scenario, and its result.

:func:`simulate` runs a :class:`~cpfkit.simulation.scenario.Scenario` with the
generated C (``backend="c"``) or with CasADi (``backend="casadi"``, the
reference), records states, commands and diagnostics at every step, and
reports the crossings of v = 0: there sign(v) makes sigma jump, which is
outside the assumption of Proposition 1 (``lim v != 0``).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from cpfkit._arrays import readonly
from cpfkit.errors import ScenarioError
from cpfkit.simulation.backends import Progress, run_casadi
from cpfkit.simulation.c_backend import run_c
from cpfkit.simulation.metrics import (
    SETTLING_HOLD_FRACTION,
    SETTLING_TOLERANCE,
    LyapunovSeries,
    error_signals,
    has_converged,
    lyapunov_series,
    peak_abs,
    settling_hold,
    settling_time,
)
from cpfkit.simulation.scenario import Scenario
from cpfkit.symbolic.control_law import law_options
from cpfkit.symbolic.coordination_law import CoordinationLaw
from cpfkit.symbolic.robot import CONTROL_NAMES, DIAGNOSTIC_NAMES, STATE_NAMES

__all__ = ["BACKENDS", "TABLE_QUANTITIES", "SimulationResult", "SpeedCrossing", "simulate",
           "speed_crossings", "table_columns"]

BACKENDS = ("c", "casadi")
_LAW = CoordinationLaw()
#: Column stem of :meth:`SimulationResult.table` -> series of :meth:`SimulationResult.series`.
TABLE_QUANTITIES = {"x": "x", "y": "y", "psi": "psi", "v": "v", "r": "r", "s": "s", "tau": "tau",
                    "xi": "xi", "xe": "x_e", "ye": "y_e", "psie": "psi_e", "F": "F", "N": "N"}


def table_columns(n: int) -> list[str]:
    """Column names of :meth:`SimulationResult.table` (and of ``trajectory.csv``) for n robots.

    Examples
    --------
    >>> table_columns(2)[:3], len(table_columns(2))
    (['t', 'x_1', 'y_1'], 27)
    """
    return ["t"] + [f"{stem}_{i + 1}" for i in range(n) for stem in TABLE_QUANTITIES]


@dataclass(frozen=True)
class SpeedCrossing:
    """A time where the speed of a robot reaches or crosses 0.

    Attributes
    ----------
    robot : int
        1-based label.
    time : float
        Crossing time [s], linear interpolation inside the step.
    direction : {"down", "up", "touch"}
        From v > 0 to v < 0, from v < 0 to v > 0, or v == 0 exactly at a sample.
    """

    robot: int
    time: float
    direction: str


def speed_crossings(t: np.ndarray, v: np.ndarray) -> tuple[SpeedCrossing, ...]:
    """Crossings of v = 0 in the sampled speeds ``v`` (K+1, n) at times ``t`` (K+1,).

    Examples
    --------
    >>> speed_crossings(np.array([0.0, 1.0, 2.0]), np.array([[1.0], [-1.0], [-2.0]]))
    (SpeedCrossing(robot=1, time=0.5, direction='down'),)
    """
    sign = np.sign(v)
    events: list[SpeedCrossing] = []
    for i in range(v.shape[1]):
        if sign[0, i] == 0:
            events.append(SpeedCrossing(i + 1, float(t[0]), "touch"))
        for k in np.flatnonzero(sign[1:, i] != sign[:-1, i]):
            a, b = v[k, i], v[k + 1, i]
            if b == 0:
                events.append(SpeedCrossing(i + 1, float(t[k + 1]), "touch"))
            elif a != 0:
                tc = t[k] + (t[k + 1] - t[k]) * a / (a - b)
                events.append(SpeedCrossing(i + 1, float(tc), "down" if a > 0 else "up"))
    return tuple(sorted(events, key=lambda e: (e.time, e.robot)))


@dataclass(frozen=True, repr=False)
class SimulationResult:
    """Trajectory of a fleet (all arrays read-only).

    Attributes
    ----------
    t : numpy.ndarray, shape (K+1,)
        Sample times ``k dt`` [s].
    states : numpy.ndarray, shape (K+1, n, 6)
        ``x, y, psi, v, r, s`` of each robot.
    controls : numpy.ndarray, shape (K+1, n, 3)
        ``F, N, s_dot`` at each sample.
    diagnostics : numpy.ndarray, shape (K+1, n, 5)
        ``x_e, y_e, psi_e, xi, eta`` at each sample.
    crossings : tuple of SpeedCrossing
        Where v = 0 (outside Proposition 1's assumption).
    backend : str
        ``"c"`` or ``"casadi"``.
    dt : float
        Step [s].
    wall_time : float
        Seconds spent integrating (including any build of the C library).
    scenario : Scenario
        What was simulated: paths, gains, graph.

    Examples
    --------
    >>> from cpfkit.simulation.scenario import default_scenario
    >>> result = simulate(default_scenario().with_time(duration=1.0), backend="casadi")
    >>> result.states.shape, result.series("v").shape, len(result.coordination_errors()[0])
    ((101, 3, 7), (101, 3), 3)
    """

    t: np.ndarray
    states: np.ndarray
    controls: np.ndarray
    diagnostics: np.ndarray
    crossings: tuple[SpeedCrossing, ...]
    backend: str
    dt: float
    wall_time: float
    scenario: Scenario

    @property
    def n(self) -> int:
        """Number of robots."""
        return int(self.states.shape[1])

    @property
    def edges(self) -> tuple[tuple[int, int], ...]:
        """1-based edges ``(i, j)`` of the graph (robot i receives xi_j)."""
        return tuple(self.scenario.graph.edge_list())

    def series(self, name: str) -> np.ndarray:
        """One quantity for all robots, shape (K+1, n): a state, command or diagnostic name."""
        for names, array in ((STATE_NAMES, self.states), (CONTROL_NAMES, self.controls),
                             (DIAGNOSTIC_NAMES, self.diagnostics)):
            if name in names:
                return array[:, :, names.index(name)]
        raise KeyError(f"unknown series {name!r}; one of "
                       f"{', '.join(STATE_NAMES + CONTROL_NAMES + DIAGNOSTIC_NAMES)}")

    def xi_differences(self, pairs: Sequence[tuple[int, int]]) -> tuple[list[str], np.ndarray]:
        """``xi_i - xi_j`` for each 1-based pair ``(i, j)``: labels and an array (K+1, len)."""
        xi = self.series("xi")
        labels = [f"xi_{i}-xi_{j}" for i, j in pairs]
        values = np.column_stack([xi[:, i - 1] - xi[:, j - 1] for i, j in pairs]) \
            if pairs else np.zeros((self.t.size, 0))
        return labels, values

    def coordination_errors(self) -> tuple[list[str], np.ndarray]:
        """``xi_i - xi_j`` over every edge ``[i, j]``: labels and an array (K+1, m)."""
        return self.xi_differences(self.edges)

    def error_signals(self) -> tuple[list[str], np.ndarray]:
        """Every error that must vanish: x_e, y_e, psi_e and eta of each robot, then the
        coordination error of each edge. Labels and an array (K+1, 4 n + m)."""
        labels = [f"{name}_{i + 1}" for name in ("x_e", "y_e", "psi_e", "eta")
                  for i in range(self.n)]
        edge_labels, _values = self.coordination_errors()
        return labels + edge_labels, error_signals(self.diagnostics, self.edges)

    def settling_time(self, tolerance: float = SETTLING_TOLERANCE) -> float | None:
        """Time after which every error of :meth:`error_signals` stays below ``tolerance``."""
        return settling_time(self.t, self.error_signals()[1], tolerance)

    def lyapunov(self) -> LyapunovSeries:
        """V (5) and V2 of each robot along the trajectory (see :func:`lyapunov_series`)."""
        g = self.scenario.gains
        tau = self.states[..., STATE_NAMES.index("tau")]
        curvature = np.stack([robot.path.curvature_at(tau[:, i])
                              for i, robot in enumerate(self.scenario.robots)], axis=-1)
        return lyapunov_series(self.states, self.controls, self.diagnostics, curvature,
                               g.as_dict(), self.scenario.law)

    def speed_targets(self) -> np.ndarray:
        """``R_i v_L``, the speed of robot i once the fleet is coordinated (eq. 8)."""
        radii = np.array([robot.path.radius for robot in self.scenario.robots])
        return np.asarray(_LAW.target_speed(radii, self.scenario.leader_speed), dtype=float)

    def summary(self, tolerance: float = SETTLING_TOLERANCE,
                hold_fraction: float = SETTLING_HOLD_FRACTION) -> dict[str, Any]:
        """Final errors, settling, actuator peaks, v = 0 crossings and wall time, as plain data.

        Keys: ``scenario``, ``backend``, ``law`` (``sigma`` and ``delta``, None
        for the paper's sigma), ``robots``, ``dt``, ``duration``,
        ``steps``, ``final_errors`` (``x_e``, ``y_e``, ``psi_e``, ``eta`` per
        robot, ``coordination`` per edge, the largest of each kind, and
        ``xi_spread``, ``max xi - min xi`` over all robots, which the edges
        alone do not see when no vertex is globally reachable),
        ``final_speeds`` and ``speed_targets`` (``R_i v_L``), ``settling``
        (``tolerance``, ``time`` or None, ``hold`` [s] and ``converged``: settled
        at least ``hold_fraction`` of the horizon before its end), ``peaks``
        (``F`` and ``N``: per robot the largest ``|value|`` and its ``time``),
        ``speed_crossings`` and ``wall_time_s``.
        """
        final = {name: [float(x) for x in self.series(name)[-1]]
                 for name in ("x_e", "y_e", "psi_e", "eta")}
        labels, values = self.coordination_errors()
        coordination = {label: float(values[-1, k]) for k, label in enumerate(labels)}
        settled = self.settling_time(tolerance)
        xi = self.series("xi")[-1]
        peaks = {name: [{"robot": i + 1, "value": p.value, "time": p.time}
                        for i, p in enumerate(peak_abs(self.t, self.series(name)))]
                 for name in ("F", "N")}
        return {
            "scenario": self.scenario.name, "backend": self.backend,
            "law": law_options(self.scenario.law), "robots": self.n,
            "dt": self.dt, "duration": float(self.t[-1]), "steps": int(self.t.size - 1),
            "final_errors": {**final, "coordination": coordination,
                             "max_abs_path_error": max(abs(x) for k in ("x_e", "y_e")
                                                       for x in final[k]),
                             "max_abs_heading_error": max(abs(x) for x in final["psi_e"]),
                             "max_abs_speed_error": max(abs(x) for x in final["eta"]),
                             "max_abs_coordination_error": max(
                                 (abs(v) for v in coordination.values()), default=0.0),
                             "xi_spread": float(np.max(xi) - np.min(xi))},
            "final_speeds": [float(v) for v in self.series("v")[-1]],
            "speed_targets": [float(x) for x in self.speed_targets()],
            "settling": {"tolerance": tolerance, "time": settled,
                         "hold": settling_hold(self.t, hold_fraction),
                         "converged": has_converged(self.t, settled, hold_fraction)},
            "peaks": peaks,
            "speed_crossings": [{"robot": c.robot, "time": c.time, "direction": c.direction}
                                for c in self.crossings],
            "wall_time_s": self.wall_time,
        }

    def table(self) -> tuple[list[str], np.ndarray]:
        """The trajectory as one table: column names and an array (K+1, 1 + 13 n).

        Columns ``t``, then for each robot i ``x_i, y_i, psi_i, v_i, r_i, s_i,
        tau_i, xi_i, xe_i, ye_i, psie_i, F_i, N_i`` (the columns of ``trajectory.csv``).
        """
        names = table_columns(self.n)
        per_robot = np.stack([self.series(name) for name in TABLE_QUANTITIES.values()], axis=-1)
        return names, np.column_stack([self.t, per_robot.reshape(self.t.size, -1)])

    def to_pandas(self) -> Any:
        """The :meth:`table` as a ``pandas.DataFrame`` (``pip install "cpfkit[pandas]"``)."""
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("SimulationResult.to_pandas needs pandas: "
                              'pip install "cpfkit[pandas]"') from None
        names, values = self.table()
        return pd.DataFrame(values, columns=names)

    def plot(self, axes: Any = None) -> Any:
        """Draw Figs. 4 and 5 of the paper for this run (see :func:`cpfkit.reports.figures`).

        Parameters
        ----------
        axes : sequence of four matplotlib Axes, optional
            Paths, speeds, coordination errors and y_e; a new 2 x 2 figure by default.

        Returns
        -------
        cpfkit.reports.figures.OverviewPlot
            The figure and the artists of each panel.
        """
        from cpfkit.reports.figures import plot_overview

        return plot_overview(self, axes)

    def __repr__(self) -> str:
        settled = self.settling_time()
        _labels, values = self.coordination_errors()
        return (f"<SimulationResult {self.scenario.name!r}: {self.n} robots, "
                f"{self.t.size - 1} steps of {self.dt:g} s ({self.backend}); final max |y_e| "
                f"{np.max(np.abs(self.series('y_e')[-1])):.2e} m, max |xi_i - xi_j| "
                f"{np.max(np.abs(values[-1]), initial=0.0):.2e}; "
                + ("not settled" if settled is None else f"settled at t = {settled:g} s")
                + f"; {len(self.crossings)} v = 0 crossings>")


def simulate(scenario: Scenario, *, backend: Literal["c", "casadi"] = "c",
             progress: Progress | None = None, cache: str | Path | None = None
             ) -> SimulationResult:
    """Integrate ``scenario`` with fixed-step RK4.

    Parameters
    ----------
    scenario : Scenario
        Fleet, gains, graph, ``dt``, ``duration`` and the law
        (:attr:`~cpfkit.simulation.scenario.Scenario.law`: which sigma).
    backend : {"c", "casadi"}
        ``"c"`` compiles the generated package with gcc (cached by hash, see
        :func:`~cpfkit.codegen.build.build_library`) and runs it through
        ctypes; ``"casadi"`` evaluates the same Functions in CasADi.
    progress : callable, optional
        ``progress(steps_done, steps_total)``, called between chunks.
    cache : path, optional
        Build cache of the C backend.

    Returns
    -------
    SimulationResult

    Raises
    ------
    ScenarioError
        For an unknown backend.
    CodegenError
        If the C library cannot be built.
    DivergenceError
        If the integration produces inf or NaN (step too large).
    """
    if backend not in BACKENDS:
        raise ScenarioError(f"backend must be one of {BACKENDS}, got {backend!r}")
    fleet = scenario.fleet_data()
    start = time.perf_counter()
    if backend == "c":
        states, controls, diags = run_c(fleet, progress, cache)
    else:
        states, controls, diags = run_casadi(fleet, progress)
    wall = time.perf_counter() - start
    t = np.arange(fleet.steps + 1) * fleet.dt
    return SimulationResult(
        t=readonly(t, float, copy=False), states=readonly(states, float, copy=False),
        controls=readonly(controls, float, copy=False),
        diagnostics=readonly(diags, float, copy=False),
        crossings=speed_crossings(t, states[:, :, STATE_NAMES.index("v")]),
        backend=backend, dt=fleet.dt, wall_time=wall, scenario=scenario)
