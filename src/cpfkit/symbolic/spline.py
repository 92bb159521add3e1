"""B-spline paths: splines of degree >= 4 from their data, and the quintic through waypoints.

* :class:`SplineCurve`: a B-spline of degree >= 4 (so that the path is C^3 and
  ``c_c``, ``dc_c/ds`` and the torque N are continuous), from knots and
  coefficients, or from control points (:meth:`SplineCurve.from_control_points`).
  Its jet is CasADi's B-spline Function and its derivative B-splines (CasADi AD),
  whose knots and coefficients become constant arrays of the generated C, with
  binary-search segment lookup.
* :func:`waypoint_curve`: the quintic spline through waypoints, with the
  chord-length parameter (so ``|q'| ~ 1``); open ends have ``q'' = q''' = 0``, so
  the straight continuation joins it C^3; closed ones are periodic.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np
from scipy.interpolate import BSpline, PPoly, make_interp_spline

from cpfkit.errors import ScenarioError
from cpfkit.symbolic.curve import Curve, as_points, distinct_points

__all__ = ["MIN_DEGREE", "MIN_WAYPOINTS", "WAYPOINT_DEGREE", "SplineCurve", "waypoint_curve"]

#: Lowest B-spline degree of a path: simple knots make a spline of degree k C^(k-1), and
#: ``dc_c/ds`` (in N through phi_dot) needs q'''.
MIN_DEGREE = 4
#: Degree of the waypoint spline: odd, so that its end conditions are symmetric.
WAYPOINT_DEGREE = 5
#: Minimum numbers of waypoints of an open and a closed path.
MIN_WAYPOINTS = {False: 2, True: 3}


def _check_degree(name: str, degree: object) -> None:
    """ScenarioError unless ``degree`` is an integer >= :data:`MIN_DEGREE` (a C^3 path)."""
    if isinstance(degree, bool) or not isinstance(degree, (int, np.integer)):
        raise ScenarioError(f"{name}.degree must be an integer, got {degree!r}")
    if degree < MIN_DEGREE:
        raise ScenarioError(f"{name}.degree must be >= {MIN_DEGREE} so that the path is C^3 "
                            f"(c_c, dc_c/ds and the torque N continuous), got {degree}")


@dataclass(frozen=True, eq=False)
class SplineCurve(Curve):
    """A B-spline curve ``q(tau) = sum_j c_j B_j,k(tau)`` on ``[t_k, t_{m}]`` (``m`` coefficients).

    Parameters
    ----------
    knots : sequence of float
        Non-decreasing, ``m + degree + 1`` of them; interior knots of multiplicity
        at most ``degree - 3`` (so that q stays C^3).
    coefficients : sequence of [x, y]
        The ``m`` control points [m].
    degree : int
        At least :data:`MIN_DEGREE` = 4.
    closed : bool
        Periodic: the knots and coefficients must already describe a periodic
        spline (as :meth:`from_control_points` and :func:`waypoint_curve` build).
    label : str
        The curve's kind in reports.
    name : str
        The field name in error messages.

    Examples
    --------
    >>> c = SplineCurve.from_control_points([[0, 0], [1, 0], [2, 0], [3, 0], [4, 0]], 4)
    >>> round(c.length, 12), c.domain
    (4.0, (0.0, 1.0))
    """

    knots: tuple[float, ...]
    coefficients: tuple[tuple[float, float], ...]
    degree: int
    closed: bool = False
    label: str = "bspline"
    name: str = field(default="path", compare=False)

    def __post_init__(self) -> None:
        name = self.name
        _check_degree(name, self.degree)
        coefficients = as_points(f"{name}.coefficients", self.coefficients, self.degree + 1)
        knots = np.array(self.knots, dtype=float).ravel()
        if not np.all(np.isfinite(knots)):
            raise ScenarioError(f"{name}.knots must be finite, got {knots.tolist()}")
        expected = coefficients.shape[0] + self.degree + 1
        if knots.size != expected:
            raise ScenarioError(f"{name}.knots must number len(coefficients) + degree + 1 = "
                                f"{expected}, got {knots.size}")
        if np.any(np.diff(knots) < 0):
            raise ScenarioError(f"{name}.knots must be non-decreasing, got {knots.tolist()}")
        t0, t1 = knots[self.degree], knots[-self.degree - 1]
        if not t1 > t0:
            raise ScenarioError(f"{name}.knots must span a domain of length > 0, got "
                                f"[{t0!r}, {t1!r}]")
        inner = knots[(knots > t0) & (knots < t1)]
        if inner.size:
            _, counts = np.unique(inner, return_counts=True)
            if counts.max() > self.degree - 3:
                raise ScenarioError(f"{name}.knots must repeat an interior knot at most "
                                    f"degree - 3 = {self.degree - 3} times (C^3), got "
                                    f"{int(counts.max())}")
        object.__setattr__(self, "knots", tuple(float(k) for k in knots))
        object.__setattr__(self, "coefficients", tuple(map(tuple, coefficients.tolist())))
        object.__setattr__(self, "degree", int(self.degree))
        self.check_regular(name)

    @classmethod
    def from_control_points(cls, points: Any, degree: int, closed: bool = False,
                            name: str = "path") -> SplineCurve:
        """A uniform B-spline of ``degree`` on control points; clamped open, or periodic.

        Open: the knots repeat ``degree + 1`` times at the ends, so the curve starts at
        the first point and ends at the last, tangent to the control polygon there.
        Closed: uniform knots and the first ``degree`` points appended, a periodic
        curve through none of them in general. The domain is [0, 1].
        """
        _check_degree(name, degree)
        pts = as_points(f"{name}.points", points, degree + 1 if not closed else 3)
        distinct_points(f"{name}.points", pts, closed)
        if closed:
            pts = np.vstack([pts, pts[:degree]])
            m = pts.shape[0]
            knots = (np.arange(m + degree + 1) - degree) / (m - degree)
        else:
            m = pts.shape[0]
            inner = np.linspace(0.0, 1.0, m - degree + 1)
            knots = np.concatenate([np.zeros(degree), inner, np.ones(degree)])
        return cls(tuple(knots), tuple(map(tuple, pts)), int(degree), closed, "bspline", name)

    @property
    def domain(self) -> tuple[float, float]:
        """``(t_k, t_m)``: the knots where the degree + 1 B-splines sum to 1."""
        return (self.knots[self.degree], self.knots[-self.degree - 1])

    @property
    def kind(self) -> str:
        return self.label

    @property
    def segments(self) -> int:
        """Number of knot intervals of positive length in the domain."""
        return int(np.unique(self.breakpoints()).size - 1)

    def breakpoints(self) -> np.ndarray:
        t0, t1 = self.domain
        k = np.array(self.knots)
        return np.unique(k[(k >= t0) & (k <= t1)])

    def _speed_candidates(self) -> np.ndarray:
        """The ends and the stationary points of ``|q'|**2``, a polynomial on each interval."""
        knots, c = np.array(self.knots), np.array(self.coefficients)
        # c[power, interval] of x' and y', highest power first, in (t - x[interval])
        dx, dy = (PPoly.from_spline(BSpline(knots, c[:, a], self.degree).derivative())
                  for a in (0, 1))
        breaks = self.breakpoints()
        found = [breaks]
        for k in range(dx.x.size - 1):
            lo, hi = dx.x[k], dx.x[k + 1]
            if not (hi > lo and lo >= breaks[0] and hi <= breaks[-1]):
                continue
            px, py = dx.c[:, k], dy.c[:, k]
            square = np.polyadd(np.polymul(px, px), np.polymul(py, py))
            roots = np.roots(np.polyder(square)) if square.size > 1 else np.array([])
            real = roots.real[np.abs(roots.imag) <= 1e-9 * (1 + np.abs(roots.real))]
            found.append(lo + real[(real > 0) & (real < hi - lo)])
        return np.unique(np.concatenate(found))

    def describe(self) -> dict[str, Any]:
        return {"kind": self.label, "degree": self.degree, "closed": self.closed,
                "knots": list(self.knots), "coefficients": [list(c) for c in self.coefficients]}

    def _jet_inside(self, tau: ca.MX) -> list[ca.MX]:
        flat = np.array(self.coefficients, dtype=float).ravel()  # x, y of each point in turn
        spline = ca.Function.bspline("cpf_bspline", [list(self.knots)], flat.tolist(),
                                     [self.degree], 2, {"lookup_mode": ["binary"]})
        t = ca.MX.sym("t")
        q = spline(t)
        d1 = ca.jacobian(q, t)
        d2 = ca.jacobian(d1, t)
        d3 = ca.jacobian(d2, t)
        jet = ca.Function("cpf_bspline_jet", [t], [q, d1, d2, d3])
        return list(jet(tau))


def waypoint_curve(points: Any, closed: bool = False, name: str = "path") -> SplineCurve:
    """The quintic spline through ``points``, with the chord-length parameter.

    Parameters
    ----------
    points : sequence of [x, y]
        At least 2 waypoints (3 for a closed path), no two consecutive ones equal
        (nor, closed, the last equal to the first).
    closed : bool
        Periodic through the points and back to the first; else open, with
        ``q'' = q''' = 0`` at both ends, so that the straight continuation beyond
        the ends joins with c_c, dc_c/ds and N continuous.

    Examples
    --------
    >>> c = waypoint_curve([[0, 0], [1, 1], [2, 0], [1, -1]], closed=True)
    >>> c.closed, c.domain[1] == 4 * 2 ** 0.5, [round(float(v), 12) for v in c.position(0.0)]
    (True, True, [0.0, 0.0])
    """
    if not isinstance(closed, bool):
        raise ScenarioError(f"{name}.closed must be true or false, got {closed!r}")
    pts = as_points(f"{name}.points", points, MIN_WAYPOINTS[closed])
    distinct_points(f"{name}.points", pts, closed)
    if closed:
        pts = np.vstack([pts, pts[:1]])
    tau = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
    k = WAYPOINT_DEGREE
    if closed:
        spline = make_interp_spline(tau, pts, k=k, bc_type="periodic")
    else:
        ends = [(2, [0.0, 0.0]), (3, [0.0, 0.0])]
        spline = make_interp_spline(tau, pts, k=k, bc_type=(ends, ends))
    return SplineCurve(tuple(spline.t), tuple(map(tuple, spline.c)), k, closed, "waypoints",
                       name)
