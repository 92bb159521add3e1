"""General paths: regular parametric curves q(tau), and the copies of them that robots follow.

Conventions (see the README): a curve is ``q(tau) = (x(tau), y(tau))`` on its
domain ``[tau0, tau1]``, regular (``q'(tau) != 0``). ``tau`` is the curve's own
parameter (the paper's t; files call it ``tau`` because ``t`` is time). From q
alone the engine computes, with no derivative typed by hand:

* the tangent angle ``psi_T = atan2(y', x')``;
* the curvature ``c_c = (x' y'' - y' x'') / |q'|**3``;
* ``dc_c/ds = (dc_c/dtau) / |q'|``, the total derivative of ``c_c`` along the jet
  (``q' -> q''``, ``q'' -> q'''``), and ``ds/dtau = |q'|``.

A curve provides its *jet* ``(q, q', q'', q''')`` at tau as a CasADi Function
(:meth:`Curve.jet_function`): CasADi AD of an expression, or CasADi's B-spline
and its derivative B-splines (whose knots and coefficients become constant
arrays of the generated C, with binary-search segment lookup). A **closed**
curve is periodic in tau with period ``tau1 - tau0``; an **open** one continues
along its end tangent beyond either end (``q'' = q''' = 0`` there).

The kinds of curve: :class:`~cpfkit.symbolic.spline.SplineCurve` and
:func:`~cpfkit.symbolic.spline.waypoint_curve` (B-splines),
:class:`~cpfkit.symbolic.composite.CompositeCurve` (lines, arcs and clothoid-like
transitions), and here :class:`ExpressionCurve`: any CasADi expression ``q(tau)``
given from Python, for example a lemniscate.

A robot follows a :class:`CurvePath`: a template curve translated by ``(dx, dy)``
and scaled by ``c > 0`` about a centre, ``q_i = center + c (q - center) + d``. Its
arc length is ``s_i = c s``, so ``R_i = ds_i/dxi = c`` and ``xi_i = s_i / c`` is the
template's arc length: C = diag(1/R_i) is constant and Proposition 2 applies.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from typing import Any

import casadi as ca
import numpy as np
from scipy.optimize import brentq

from cpfkit.errors import ScenarioError
from cpfkit.symbolic.backend import CASADI, Ops

__all__ = [
    "GEOMETRY_NAMES",
    "JET_NAMES",
    "JOINT_ATOL",
    "Curve",
    "CurvePath",
    "ExpressionCurve",
    "as_points",
    "curve_geometry",
    "distinct_points",
    "geometry_function",
]

#: Entries of a jet ``(q, q', q'', q''')`` at tau, in this order.
JET_NAMES = ("x", "y", "dx", "dy", "ddx", "ddy", "dddx", "dddy")
#: Outputs of :func:`geometry_function`.
GEOMETRY_NAMES = ("psi_T", "c_c", "dc_ds", "speed")
#: Samples per knot interval of the regularity check ``|q'| > 0``.
REGULARITY_SAMPLES = 16
#: A curve is regular when ``min |q'| > REGULARITY_RTOL * max |q'|`` over those samples.
REGULARITY_RTOL = 1e-6
#: Curvatures (1/m) and their derivatives (1/m^2) below this are 0 at a joint.
JOINT_ATOL = 1e-9
#: Gauss-Legendre nodes per piece of the arc-length quadrature (exact for polynomial |q'|^2
#: pieces far beyond double precision at this order, for pieces of smooth curves).
_GAUSS_NODES = 24
_EXPRESSION_PIECES = 256


def curve_geometry(first: Sequence[Any], second: Sequence[Any], third: Sequence[Any],
                   ops: Ops) -> tuple[Any, Any, Any, Any]:
    """``(psi_T, c_c, dc_c/ds, |q'|)`` from the derivatives of q at one parameter.

    Parameters
    ----------
    first, second, third : pairs
        ``(x', y')``, ``(x'', y'')`` and ``(x''', y''')``. For the total derivative
        ``first`` and ``second`` must be symbols (SX symbols or sympy symbols).
    ops : Ops
        Symbolic engine.

    Notes
    -----
    ``c_c = (x' y'' - y' x'') / |q'|**3``; ``dc_c/dtau`` is the engine's total
    derivative of that expression when ``q'`` moves at ``q''`` and ``q''`` at
    ``q'''``; ``dc_c/ds = (dc_c/dtau) / |q'|``.

    Examples
    --------
    The unit circle ``(cos tau, sin tau)`` at tau = 0: heading pi/2, curvature 1.

    >>> import sympy as sp
    >>> from cpfkit.symbolic.backend import SYMPY
    >>> d = sp.symbols("a b c d", real=True)
    >>> out = curve_geometry(d[:2], d[2:], (0, -1), SYMPY)
    >>> [sp.simplify(e.subs({d[0]: 0, d[1]: 1, d[2]: -1, d[3]: 0})) for e in out]
    [pi/2, 1, 0, 1]
    """
    dx, dy = first
    ddx, ddy = second
    speed = ops.hypot(dx, dy)
    c_c = (dx * ddy - dy * ddx) / speed ** 3
    dc_dtau = ops.total_derivative(c_c, [dx, dy, ddx, ddy], [ddx, ddy, *third])
    return ops.atan2(dy, dx), c_c, dc_dtau / speed, speed


@dataclass(frozen=True, eq=False)
class Curve:
    """Base of the general paths: a regular curve ``q(tau)`` on ``domain``.

    Every subclass has ``domain``, ``(tau0, tau1)``, and ``closed``, whether q
    is periodic with period ``tau1 - tau0``. It gives :meth:`_jet_inside`, the
    jet at a parameter inside the domain; this class adds the periodic wrap (closed) or the straight
    continuation (open), the CasADi jet Function, and numeric evaluation.
    """

    @property
    def kind(self) -> str:
        """A word for reports: ``"waypoints"``, ``"bspline"`` or ``"expression"``."""
        raise NotImplementedError

    def _jet_inside(self, tau: ca.MX) -> list[ca.MX]:
        """``[q, q', q'', q''']`` (2-vectors) at ``tau`` within the domain."""
        raise NotImplementedError

    def breakpoints(self) -> np.ndarray:
        """Parameters at which the curve's pieces meet, ends included (for quadrature)."""
        t0, t1 = self.domain
        return np.linspace(t0, t1, _EXPRESSION_PIECES + 1)

    def describe(self) -> dict[str, Any]:
        """Plain data that identifies the curve (for hashes and reports)."""
        raise NotImplementedError

    def joints(self) -> list[tuple[float, str]]:
        """``(tau, what)`` of each point where c_c or dc_c/ds jumps, so that N jumps there.

        A curve is C^3 inside its domain; an open one may still jump where its straight
        continuation begins, if its end curvature (or its derivative) is not 0.
        """
        if self.closed:
            return []
        out = []
        for tau in self.domain:
            jet = self.jet(np.array([tau]))
            _, c_c, dc_ds, _ = (float(v) for v in geometry_function()(jet[0]))
            where = "start" if tau == self.domain[0] else "end"
            if abs(c_c) > JOINT_ATOL:
                out.append((tau, f"{where}: c_c jumps from {c_c:.4g} 1/m to 0 on the "
                                 "straight beyond"))
            elif abs(dc_ds) > JOINT_ATOL:
                out.append((tau, f"{where}: dc_c/ds jumps from {dc_ds:.4g} 1/m^2 to 0 on the "
                                 "straight beyond"))
        return out

    @cached_property
    def jet_function(self) -> ca.Function:
        """CasADi Function ``tau -> jet`` (8 entries, :data:`JET_NAMES`) for every real tau."""
        tau = ca.MX.sym("tau")
        t0, t1 = self.domain
        if self.closed:
            period = t1 - t0
            inside = tau - period * ca.floor((tau - t0) / period)
            q, d1, d2, d3 = self._jet_inside(inside)
        else:
            clamped = ca.fmin(ca.fmax(tau, t0), t1)
            q, d1, d2, d3 = self._jet_inside(clamped)
            within = ca.logic_and(tau >= t0, tau <= t1)
            q = q + (tau - clamped) * d1
            d2, d3 = ca.if_else(within, d2, 0), ca.if_else(within, d3, 0)
        return ca.Function("cpf_curve_jet", [tau], [ca.vertcat(q, d1, d2, d3)], ["tau"], ["jet"])

    # ------------------------------------------------------------------ numeric evaluation
    def jet(self, tau: Any) -> np.ndarray:
        """The jet at each ``tau`` (array), shape ``(*tau.shape, 8)``."""
        t = np.asarray(tau, dtype=float)
        flat = t.reshape(1, -1)
        if flat.size == 0:
            return np.zeros((*t.shape, len(JET_NAMES)))
        out = np.asarray(self.jet_function.map(flat.shape[1])(flat), dtype=float)
        return out.T.reshape(*t.shape, len(JET_NAMES))

    def position(self, tau: Any) -> tuple[np.ndarray, np.ndarray]:
        """``q(tau)`` [m]."""
        j = self.jet(tau)
        return j[..., 0], j[..., 1]

    def speed(self, tau: Any) -> np.ndarray:
        """``|q'(tau)| = ds/dtau``."""
        j = self.jet(tau)
        return np.hypot(j[..., 2], j[..., 3])

    @cached_property
    def _arc_table(self) -> tuple[np.ndarray, np.ndarray]:
        breaks = np.unique(self.breakpoints())
        nodes, weights = np.polynomial.legendre.leggauss(_GAUSS_NODES)
        lo, hi = breaks[:-1, None], breaks[1:, None]
        t = (lo + hi) / 2 + (hi - lo) / 2 * nodes
        pieces = ((hi - lo)[:, 0] / 2) * (self.speed(t) @ weights)
        return breaks, np.concatenate([[0.0], np.cumsum(pieces)])

    @property
    def length(self) -> float:
        """Arc length of the curve over its domain [m]."""
        return float(self._arc_table[1][-1])

    def arc_length(self, tau: float) -> float:
        """Arc length from ``tau0`` to ``tau`` [m] (negative before tau0; laps for closed)."""
        t0, t1 = self.domain
        breaks, table = self._arc_table
        tau = float(tau)
        if self.closed:
            laps = math.floor((tau - t0) / (t1 - t0))
            return laps * self.length + self.arc_length(tau - laps * (t1 - t0)) \
                if laps else self._within(tau, breaks, table)
        if tau < t0:
            return float((tau - t0) * self.speed(t0))
        if tau > t1:
            return self.length + float((tau - t1) * self.speed(t1))
        return self._within(tau, breaks, table)

    def _within(self, tau: float, breaks: np.ndarray, table: np.ndarray) -> float:
        k = int(np.clip(np.searchsorted(breaks, tau, side="right") - 1, 0, breaks.size - 2))
        nodes, weights = np.polynomial.legendre.leggauss(_GAUSS_NODES)
        lo = breaks[k]
        t = lo + (tau - lo) / 2 * (nodes + 1)
        return float(table[k] + (tau - lo) / 2 * (self.speed(t) @ weights))

    def parameter_at(self, s: float) -> float:
        """The tau at arc length ``s`` from ``tau0`` (the inverse of :meth:`arc_length`)."""
        t0, t1 = self.domain
        length = self.length
        s = float(s)
        if self.closed:
            laps = math.floor(s / length)
            return laps * (t1 - t0) + self._invert(s - laps * length)
        if s < 0:
            return t0 + s / float(self.speed(t0))
        if s > length:
            return t1 + (s - length) / float(self.speed(t1))
        return self._invert(s)

    def _invert(self, s: float) -> float:
        t0, t1 = self.domain
        if s <= 0:
            return t0
        if s >= self.length:
            return t1
        breaks, table = self._arc_table
        return float(brentq(lambda t: self._within(t, breaks, table) - s, t0, t1,
                            xtol=1e-14 * max(1.0, abs(t1)), rtol=4 * np.finfo(float).eps))

    def samples(self, count: int) -> np.ndarray:
        """``count`` parameters spread over the domain, its knots among them (for drawing)."""
        t0, t1 = self.domain
        return np.unique(np.concatenate([np.linspace(t0, t1, count), self.breakpoints()]))

    def _speed_candidates(self) -> np.ndarray:
        """Parameters at which to look for the least ``|q'|``: samples of each piece."""
        breaks = np.unique(self.breakpoints())
        fractions = np.linspace(0.0, 1.0, REGULARITY_SAMPLES + 1)
        return (breaks[:-1, None] + (breaks[1:] - breaks[:-1])[:, None] * fractions).ravel()

    def check_regular(self, name: str) -> None:
        """Raise ScenarioError unless ``|q'| > 0`` along the curve and its length is > 0.

        The least ``|q'|`` is sought at :meth:`_speed_candidates`: for a spline, the
        exact minima of the polynomial ``|q'|**2`` on each knot interval; for an
        expression, :data:`REGULARITY_SAMPLES` samples of each of its pieces.
        """
        t = self._speed_candidates()
        speed = self.speed(t)
        if not np.all(np.isfinite(speed)):
            raise ScenarioError(f"{name} is not finite along the curve")
        top = float(speed.max())
        if not top > 0 or not self.length > 0:
            raise ScenarioError(f"{name} must have a length > 0 (a regular curve, q' != 0), "
                                f"got a curve of length {self.length:g} m")
        k = int(np.argmin(speed))
        if not speed[k] > REGULARITY_RTOL * top:
            raise ScenarioError(
                f"{name} must be a regular curve (|q'(tau)| > 0), got |q'| = {speed[k]:.3g} at "
                f"tau = {t[k]:.6g} (max {top:.3g}): a cusp; move the points apart or add some")


def as_points(name: str, points: Any, minimum: int) -> np.ndarray:
    try:
        array = np.array(points, dtype=float)
    except (TypeError, ValueError):
        raise ScenarioError(f"{name} must be a list of points [x, y], got {points!r}") from None
    if array.ndim != 2 or array.shape[1] != 2:
        raise ScenarioError(f"{name} must be a list of points [x, y], got shape "
                            f"{list(array.shape)}")
    if not np.all(np.isfinite(array)):
        k = int(np.argmax(~np.all(np.isfinite(array), axis=1)))
        raise ScenarioError(f"{name}[{k}] must be finite, got {array[k].tolist()}")
    if array.shape[0] < minimum:
        raise ScenarioError(f"{name} must list at least {minimum} points, got {array.shape[0]}")
    return array


def distinct_points(name: str, points: np.ndarray, closed: bool) -> None:
    steps = np.hypot(*np.diff(points, axis=0).T)
    if np.any(steps == 0):
        k = int(np.argmax(steps == 0))
        raise ScenarioError(f"{name}[{k + 1}] must differ from {name}[{k}] (consecutive points "
                            f"repeat), got {points[k + 1].tolist()} twice")
    if closed and points.shape[0] > 1 and np.all(points[0] == points[-1]):
        raise ScenarioError(f"{name} of a closed path must not repeat the first point at the "
                            f"end (the spline closes itself), got {points[0].tolist()} twice")


@dataclass(frozen=True, eq=False)
class ExpressionCurve(Curve):
    """A curve given as a CasADi expression ``q(tau)`` (from Python; files take only data).

    Parameters
    ----------
    function : callable or casadi.Function
        ``tau -> (x, y)``: a Function of one scalar input and a 2-vector output,
        or a Python callable on a CasADi SX symbol (``ca.sin`` etc.).
    domain : (float, float)
        ``(tau0, tau1)``, ``tau1 > tau0``.
    closed : bool
        Periodic with period ``tau1 - tau0`` (q must then be periodic itself).

    Examples
    --------
    The lemniscate of Gerono, a figure eight:

    >>> import math, casadi as ca
    >>> c = ExpressionCurve(lambda t: (ca.sin(t), ca.sin(t) * ca.cos(t)), (0.0, 2 * math.pi),
    ...                     closed=True)
    >>> round(float(c.speed(0.0)), 12)  # |q'(0)| = |(1, 1)|
    1.414213562373
    """

    function: Callable[[Any], Any] | ca.Function
    domain: tuple[float, float]
    closed: bool = False
    name: str = "path"

    def __post_init__(self) -> None:
        t0, t1 = (float(v) for v in self.domain)
        if not (math.isfinite(t0) and math.isfinite(t1) and t1 > t0):
            raise ScenarioError(f"{self.name}.domain must be finite with tau1 > tau0, got "
                                f"{list(self.domain)}")
        object.__setattr__(self, "domain", (t0, t1))
        self.check_regular(self.name)

    @property
    def kind(self) -> str:
        return "expression"

    @cached_property
    def _expression(self) -> ca.Function:
        t = ca.SX.sym("t")
        f = self.function
        q = ca.SX(f(t)) if isinstance(f, ca.Function) else ca.vertcat(*f(t))
        if q.shape != (2, 1):
            raise ScenarioError(f"{self.name} must give q(tau) = (x, y), got shape {q.shape}")
        d1 = ca.jacobian(q, t)
        d2 = ca.jacobian(d1, t)
        d3 = ca.jacobian(d2, t)
        return ca.Function("cpf_expression_jet", [t], [q, d1, d2, d3])

    def describe(self) -> dict[str, Any]:
        return {"kind": "expression", "closed": self.closed, "domain": list(self.domain),
                "function": self._expression.serialize()}

    def _jet_inside(self, tau: ca.MX) -> list[ca.MX]:
        return list(self._expression(tau))


@dataclass(frozen=True)
class CurvePath:
    """The path of one robot: a template curve translated and scaled about a centre.

    ``q_i(tau) = center + scale (q(tau) - center) + translate``. Its arc length is
    ``scale`` times the template's, so ``R = ds/dxi = scale`` and ``xi = s / R``
    is the template's arc length.

    Parameters
    ----------
    curve : Curve
        The template.
    translate : (float, float), default (0, 0)
        ``(dx, dy)`` [m].
    scale : float, default 1
        ``c > 0``.
    center : (float, float), default (0, 0)
        The fixed point of the scaling [m].
    template : str
        The template's name (in reports); robots that share one template are
        copies of one path.
    name : str
        The field name in error messages.

    Examples
    --------
    >>> from cpfkit.symbolic.spline import waypoint_curve
    >>> c = waypoint_curve([[0, 0], [4, 0], [4, 4], [0, 4]], closed=True)
    >>> p = CurvePath(c, translate=(1.0, 0.0), scale=2.0)
    >>> p.radius, [round(float(v), 9) + 0.0 for v in p.points(0.0)]
    (2.0, [1.0, 0.0])
    """

    curve: Curve
    translate: tuple[float, float] = (0.0, 0.0)
    scale: float = 1.0
    center: tuple[float, float] = (0.0, 0.0)
    template: str = ""
    name: str = field(default="path", compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.curve, Curve):
            raise ScenarioError(f"{self.name}.curve must be a Curve, got {self.curve!r}")
        scale = self.scale
        if isinstance(scale, bool) or not isinstance(scale, (int, float)) \
                or not math.isfinite(scale) or not scale > 0:
            raise ScenarioError(f"{self.name}.scale must be finite and > 0, got {scale!r}")
        object.__setattr__(self, "scale", float(scale))
        for key in ("translate", "center"):
            pair = tuple(float(v) for v in getattr(self, key))
            if len(pair) != 2 or not all(math.isfinite(v) for v in pair):
                raise ScenarioError(f"{self.name}.{key} must be a finite pair [x, y], got "
                                    f"{getattr(self, key)!r}")
            object.__setattr__(self, key, pair)

    @property
    def radius(self) -> float:
        """``R = ds/dxi = scale``."""
        return self.scale

    @property
    def offset(self) -> tuple[float, float]:
        """``o`` in ``q_i = o + scale q``: ``center (1 - scale) + translate``."""
        c, d = self.center, self.translate
        return (c[0] * (1 - self.scale) + d[0], c[1] * (1 - self.scale) + d[1])

    def xi(self, s: Any) -> Any:
        """Coordination parameter ``xi = s / R``."""
        return s / self.radius

    def jet(self, tau: Any) -> np.ndarray:
        """The jet of ``q_i`` at each tau, shape ``(*tau.shape, 8)``."""
        j = self.curve.jet(tau) * self.scale
        j[..., 0] += self.offset[0]
        j[..., 1] += self.offset[1]
        return j

    def points(self, tau: Any) -> tuple[np.ndarray, np.ndarray]:
        """``q_i(tau)`` [m] at each tau (numpy)."""
        j = self.jet(tau)
        return j[..., 0], j[..., 1]

    def geometry(self, tau: Any) -> dict[str, np.ndarray]:
        """``psi_T``, ``c_c``, ``dc_ds`` and ``speed`` at each tau (by :func:`curve_geometry`)."""
        j = self.jet(tau).reshape(-1, len(JET_NAMES))
        out = geometry_function().map(j.shape[0])(j.T)
        shape = np.shape(tau)
        return {k: np.asarray(v, dtype=float).reshape(shape)
                for k, v in zip(GEOMETRY_NAMES, out, strict=True)}

    def curvature_at(self, tau: Any) -> np.ndarray:
        """``c_c(tau)`` [1/m] at each tau (numpy)."""
        return self.geometry(tau)["c_c"]

    def parameter_at(self, s: float) -> float:
        """The tau at arc length ``s`` [m] of this copy (``s / scale`` on the template)."""
        return self.curve.parameter_at(s / self.scale)

    def arc_length(self, tau: float) -> float:
        """Arc length [m] of this copy from the template's ``tau0`` to ``tau``."""
        return self.scale * self.curve.arc_length(tau)


@lru_cache(maxsize=1)
def geometry_function() -> ca.Function:
    """SX Function ``jet -> (psi_T, c_c, dc_ds, speed)`` of :func:`curve_geometry`."""
    jet = ca.SX.sym("jet", len(JET_NAMES))
    parts = ca.vertsplit(jet)
    out = curve_geometry(parts[2:4], parts[4:6], parts[6:8], CASADI)
    return ca.Function("cpf_curve_geometry", [jet], list(out), ["jet"], list(GEOMETRY_NAMES))
