"""Claims on general paths q(tau): the moving frame, eq. (1), and the spline geometry.

=====  ============  ==========================================================
id     equation      statement
=====  ============  ==========================================================
B1     Sec. II       c_c and dc_c/ds of splines as evaluated agree with scipy + mpmath
=====  ============  ==========================================================

Claims P1 and K1 (:mod:`~cpfkit.verification.path_following`) call the two exact
helpers here for the general path: :func:`curve_frame_outcome` (the frame at
``q(tau)`` is arc-length consistent: unit tangent, ``d psi_T/ds = c_c`` and the
``dc_c/ds`` of :func:`~cpfkit.symbolic.curve.curve_geometry`, in sympy and in the
CasADi graph that is evaluated and compiled) and :func:`curve_kinematics_outcome`
(eq. (1) with the target moving at ``tau_dot = s_dot / |q'(tau)|``).

Each helper takes the geometry (or the evaluation) under test as a parameter,
so that the tests hand it a mutant and watch it fail.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any, cast

import casadi as ca
import mpmath
import numpy as np
import sympy as sp
from scipy.interpolate import BSpline

from cpfkit.symbolic.backend import SYMPY, Ops
from cpfkit.symbolic.curve import JET_NAMES, CurvePath, curve_geometry, geometry_function
from cpfkit.symbolic.frenet import frame_errors
from cpfkit.symbolic.kinematics import ErrorState, error_kinematics, unicycle
from cpfkit.symbolic.spline import SplineCurve, waypoint_curve
from cpfkit.verification.exact import casadi_to_sympy, residual
from cpfkit.verification.registry import Outcome, VerifyContext, claim

__all__ = [
    "B1_CLOSED_POINTS",
    "B1_OPEN_POINTS",
    "B1_TOL",
    "Geometry",
    "SplineEvaluation",
    "b1_paths",
    "curve_frame_outcome",
    "curve_kinematics_outcome",
    "reference_geometry",
    "spline_geometry_outcome",
]

#: ``geometry(first, second, third, ops) -> (psi_T, c_c, dc_ds, speed)``, as
#: :func:`~cpfkit.symbolic.curve.curve_geometry`.
Geometry = Callable[[Sequence[Any], Sequence[Any], Sequence[Any], Ops], tuple[Any, ...]]
#: ``evaluate(path, tau) -> {"psi_T", "c_c", "dc_ds", "speed": array}``, as
#: :meth:`CurvePath.geometry <cpfkit.symbolic.curve.CurvePath.geometry>`.
SplineEvaluation = Callable[[CurvePath, np.ndarray], Mapping[str, np.ndarray]]


def _show(expr: Any, limit: int = 80) -> str:
    text = str(expr)
    return text if len(text) <= limit else text[:limit] + "..."


# --------------------------------------------------------------------------- exact helpers
def _generic_curve() -> tuple[Any, list[Any], tuple[Any, ...]]:
    """``tau``, the jet ``[X, Y, X', Y', ..., Y''']`` of generic real ``X(tau), Y(tau)``, and
    one real symbol per entry of the jet (named as :data:`~cpfkit.symbolic.curve.JET_NAMES`)."""
    tau = sp.Symbol("tau", real=True)
    X, Y = (sp.Function(n, real=True)(tau) for n in ("X", "Y"))
    derivatives = [e for k in range(4) for e in (X.diff(tau, k), Y.diff(tau, k))]
    return tau, derivatives, sp.symbols(" ".join(f"q_{n}" for n in JET_NAMES), real=True)


def _on_curve(geometry: Geometry, derivatives: list[Any], jet: tuple[Any, ...]
              ) -> tuple[tuple[Any, ...], tuple[Any, ...]]:
    """``geometry`` on the jet symbols, and the same with the derivatives of q(tau) put in.

    ``geometry`` takes symbols (its total derivative differentiates with respect to
    ``q'`` and ``q''``); the derivatives of ``X(tau), Y(tau)`` go in afterwards, so
    that sympy's ``d/dtau`` can then be compared with what ``geometry`` claims.
    """
    on_symbols = tuple(sp.sympify(e) for e in geometry(jet[2:4], jet[4:6], jet[6:8], SYMPY))
    rules = dict(zip(jet, derivatives, strict=True))
    return on_symbols, tuple(e.subs(rules, simultaneous=True) for e in on_symbols)


def _as_symbols(expr: Any, derivatives: list[Any], jet: tuple[Any, ...]) -> Any:
    # xreplace works top-down, so X'' becomes its symbol before X inside it is looked at.
    return sp.sympify(expr).xreplace(dict(zip(derivatives, jet, strict=True)))


def _rendering_residuals(geometry: Geometry, rendering: ca.Function, jet: tuple[Any, ...]
                         ) -> list[tuple[str, Any]]:
    """Residuals ``rendering - geometry(SYMPY)`` per output, ``rendering`` read back exactly."""
    sx = ca.SX.sym("jet", len(JET_NAMES))
    names = {sx[k].name(): jet[k] for k in range(len(JET_NAMES))}
    read = casadi_to_sympy(list(rendering.call([sx])), names)
    wanted = geometry(jet[2:4], jet[4:6], jet[6:8], SYMPY)
    return [(rendering.name_out(k), residual(got - want))
            for k, (got, want) in enumerate(zip(read, wanted, strict=True))]


def curve_frame_outcome(geometry: Geometry = curve_geometry,
                        rendering: ca.Function | None = None) -> Outcome:
    """Prove that the frame of ``geometry`` at ``q(tau)`` is the arc-length frame of q.

    For generic real ``X(tau), Y(tau)`` (sympy functions), with ``psi_T, c_c,
    dc_ds, speed`` from ``geometry`` on their derivatives, each of these
    residuals must reduce to 0 (:func:`~cpfkit.verification.exact.residual`):

    * ``speed = |q'| = ds/dtau``;
    * ``(cos psi_T, sin psi_T) = q' / |q'|``: the unit tangent, ``dp/ds``;
    * ``(d psi_T/dtau) / |q'| = c_c``: ``d psi_T/ds = c_c`` (Sec. II);
    * ``(d c_c/dtau) / |q'| = dc_ds``, by sympy's derivative of ``c_c(tau)``;
    * ``rendering`` (default :func:`~cpfkit.symbolic.curve.geometry_function`,
      the CasADi graph that the code evaluates and compiles), read back into
      sympy operation by operation, equals ``geometry`` in sympy, per output.

    Parameters
    ----------
    geometry : callable, optional
        ``(first, second, third, ops) -> (psi_T, c_c, dc_ds, speed)``, as
        :func:`~cpfkit.symbolic.curve.curve_geometry` (the default).
    rendering : casadi.Function, optional
        ``jet -> (psi_T, c_c, dc_ds, speed)``; default ``geometry_function()``.

    Returns
    -------
    Outcome
        Passed when every residual is 0; the detail names the first that is not.

    Examples
    --------
    >>> curve_frame_outcome().passed
    True
    """
    tau, derivatives, jet = _generic_curve()
    _, (psi_T, c_c, dc_ds, speed) = _on_curve(geometry, derivatives, jet)
    dx, dy = derivatives[2:4]
    checks = (
        ("ds/dtau = |q'|", speed - sp.sqrt(dx**2 + dy**2)),
        ("cos psi_T = x'/|q'|", sp.cos(psi_T) - dx / sp.sqrt(dx**2 + dy**2)),
        ("sin psi_T = y'/|q'|", sp.sin(psi_T) - dy / sp.sqrt(dx**2 + dy**2)),
        ("d psi_T/ds = (d psi_T/dtau)/|q'| = c_c", sp.diff(psi_T, tau) / speed - c_c),
        ("dc_c/ds = (d c_c/dtau)/|q'|", sp.diff(c_c, tau) / speed - dc_ds),
    )
    for name, expr in checks:
        res = residual(sp.expand_trig(_as_symbols(expr, derivatives, jet)))
        if res != 0:
            return Outcome(False, f"general path q(tau): {name} fails by {_show(res)}")
    rendering = geometry_function() if rendering is None else rendering
    for name, res in _rendering_residuals(geometry, rendering, jet):
        if res != 0:
            return Outcome(False, f"general path q(tau): the CasADi {name} read back differs "
                                  f"from the sympy one by {_show(res)}")
    return Outcome(True, "general q(tau): ds/dtau = |q'|, (cos psi_T, sin psi_T) = q'/|q'|, "
                         "d psi_T/ds = c_c = (x'y'' - y'x'')/|q'|^3 and dc_ds = "
                         "(dc_c/dtau)/|q'| for generic X(tau), Y(tau), and the CasADi "
                         "geometry_function read back equals it")


def curve_kinematics_outcome(geometry: Geometry = curve_geometry) -> Outcome:
    """Prove eq. (1) for the frame at ``q(tau)`` with ``tau_dot = s_dot / |q'(tau)|``.

    For generic real ``X(tau), Y(tau)``, the frame sits at ``(X, Y)`` with the
    ``psi_T(tau)`` of ``geometry``; the robot moves by :func:`unicycle` and the
    target's parameter at ``tau_dot = s_dot / speed(tau)`` (both from
    ``geometry``). The time derivatives of ``x_e, y_e`` (by
    :func:`~cpfkit.symbolic.frenet.frame_errors`) and of ``psi_e = psi - psi_T``
    must equal :func:`~cpfkit.symbolic.kinematics.error_kinematics` with the
    ``c_c(tau)`` of ``geometry``, identically.

    Parameters
    ----------
    geometry : callable, optional
        As :func:`curve_frame_outcome`.

    Returns
    -------
    Outcome
    """
    tau, derivatives, jet = _generic_curve()
    _, (psi_T, c_c, _, speed) = _on_curve(geometry, derivatives, jet)
    x, y, psi, v, r, s, s_dot = sp.symbols("x y psi v r s s_dot", real=True)
    x_e, y_e = frame_errors(x, y, derivatives[0], derivatives[1], psi_T, SYMPY)
    psi_e = psi - psi_T
    rates = (*unicycle(v, psi, r, SYMPY), s_dot / speed)
    derived = [SYMPY.total_derivative(e, [x, y, psi, tau], rates) for e in (x_e, y_e, psi_e)]
    claimed = error_kinematics(ErrorState(x_e, y_e, psi_e, v, r, s), s_dot, c_c, SYMPY)
    for name, d, c in zip(("x_e'", "y_e'", "psi_e'"), derived, claimed, strict=True):
        res = residual(sp.expand_trig(sp.expand(_as_symbols(d - c, derivatives, jet))))
        if res != 0:
            return Outcome(False, f"general path q(tau): {name} differs from eq. (1) by "
                                  f"{_show(res)}")
    return Outcome(True, "general q(tau) with tau_dot = s_dot/|q'(tau)|: x_e', y_e', psi_e' "
                         "of the frame at q(tau) equal eq. (1) with c_c(tau) identically")


# --------------------------------------------------------------------------- B1
#: Waypoints of B1's open spline (curvature of both signs, |c_c| up to ~2.6 1/m).
B1_OPEN_POINTS = ((0.0, 0.0), (2.0, 1.0), (4.0, 0.0), (6.0, 2.5), (8.0, 1.0), (10.0, 1.5))
#: Waypoints of B1's closed spline (a convex loop).
B1_CLOSED_POINTS = ((0.0, 0.0), (3.0, 1.0), (4.0, 4.0), (1.0, 5.0), (-1.5, 2.0))
#: Largest relative error of B1, relative to ``max(|reference|, 1)``.
B1_TOL = 1e-9
#: Samples of each path of B1, besides its knots and the points next to them.
B1_SAMPLES = 2000
#: Distances from each knot, relative to the domain length, of B1's near-knot samples.
_NEAR_KNOT = (1e-12, 1e-9, 1e-6)
_DIGITS = 40


def b1_paths() -> tuple[tuple[str, CurvePath], ...]:
    """The paths of claim B1: the open and the closed waypoint splines, and a scaled copy.

    The copy is the closed spline scaled by 2.5 about (1, 1) and translated by
    (1.5, -2), so its ``c_c`` is the template's / 2.5.
    """
    closed = waypoint_curve(B1_CLOSED_POINTS, closed=True)
    return (("open", CurvePath(waypoint_curve(B1_OPEN_POINTS))),
            ("closed", CurvePath(closed)),
            ("closed x2.5", CurvePath(closed, translate=(1.5, -2.0), scale=2.5,
                                      center=(1.0, 1.0))))


def _sample_parameters(curve: SplineCurve, count: int) -> np.ndarray:
    """``count`` parameters across the domain, its knots, and points just either side of them."""
    t0, t1 = curve.domain
    knots = curve.breakpoints()
    near = np.array(_NEAR_KNOT) * (t1 - t0)
    around = (knots[:, None] + np.concatenate([-near, near])[None, :]).ravel()
    tau = np.concatenate([np.linspace(t0, t1, count), knots, around])
    return np.unique(tau[(tau >= t0) & (tau <= t1)])


def reference_geometry(curve: SplineCurve, tau: np.ndarray, scale: float = 1.0
                       ) -> dict[str, np.ndarray]:
    """``psi_T, c_c, dc_ds, speed`` of ``curve`` scaled by ``scale``, by scipy and mpmath.

    The derivatives 1..3 of ``q`` come from scipy's ``BSpline(knots, coefficients,
    degree)`` (float64); the rest is computed from them in mpmath at 40 digits, by
    the closed forms (``N = x'y'' - y'x''``, ``D = x'x'' + y'y''``, ``S = |q'|^2``):
    ``c_c = N / S^(3/2)`` and ``dc_c/ds = ((x'y''' - y'x''') S - 3 N D) / S^3``.
    A copy scaled by ``c`` has ``psi_T`` unchanged, speed ``c |q'|``, curvature
    ``c_c / c`` and ``dc_c/ds / c^2``.

    Returns
    -------
    dict of str to numpy.ndarray
        Keys ``psi_T, c_c, dc_ds, speed``; the mpmath results rounded to float64.

    Examples
    --------
    The parabola ``(t, t^2)`` as a quintic Bezier curve has ``c_c = 2`` at t = 0:

    >>> parabola = SplineCurve.from_control_points(
    ...     [(i / 5, i * (i - 1) / 20) for i in range(6)], 5)
    >>> out = reference_geometry(parabola, np.array([0.0, 0.5]))
    >>> [round(float(v), 12) for v in out["c_c"]], [round(float(v), 12) for v in out["dc_ds"]]
    ([2.0, 0.707106781187], [0.0, -1.5])
    """
    spline = BSpline(np.array(curve.knots), np.array(curve.coefficients), curve.degree)
    d1, d2, d3 = (spline(tau, nu) for nu in (1, 2, 3))
    out: dict[str, list[float]] = {"psi_T": [], "c_c": [], "dc_ds": [], "speed": []}
    with mpmath.workdps(_DIGITS):
        c = mpmath.mpf(scale)
        for (x1, y1), (x2, y2), (x3, y3) in zip(d1.tolist(), d2.tolist(), d3.tolist(),
                                                 strict=True):
            x1, y1, x2, y2, x3, y3 = (mpmath.mpf(v) for v in (x1, y1, x2, y2, x3, y3))
            square = x1 * x1 + y1 * y1
            cross = x1 * y2 - y1 * x2
            dot = x1 * x2 + y1 * y2
            out["psi_T"].append(float(mpmath.atan2(y1, x1)))
            out["speed"].append(float(c * mpmath.sqrt(square)))
            out["c_c"].append(float(cross / (square * mpmath.sqrt(square)) / c))
            out["dc_ds"].append(float(((x1 * y3 - y1 * x3) * square - 3 * cross * dot)
                                      / square**3 / (c * c)))
    return {k: np.array(v) for k, v in out.items()}


def _code_geometry(path: CurvePath, tau: np.ndarray) -> Mapping[str, np.ndarray]:
    return path.geometry(tau)


def _errors(got: Mapping[str, np.ndarray], ref: Mapping[str, np.ndarray]
            ) -> dict[str, float]:
    out = {}
    for name, want in ref.items():
        diff = np.asarray(got[name], dtype=float) - want
        if name == "psi_T":  # an angle: the difference modulo 2 pi
            diff = (diff + np.pi) % (2 * np.pi) - np.pi
        rel = np.abs(diff) / np.maximum(np.abs(want), 1.0)
        out[name] = float(np.max(np.where(np.isfinite(rel), rel, np.inf), initial=0.0))
    return out


def spline_geometry_outcome(evaluate: SplineEvaluation = _code_geometry,
                            samples: int = B1_SAMPLES) -> Outcome:
    """Compare ``evaluate`` on the paths of :func:`b1_paths` with :func:`reference_geometry`.

    Parameters
    ----------
    evaluate : callable, optional
        ``(path, tau) -> {"psi_T", "c_c", "dc_ds", "speed"}``; default
        :meth:`CurvePath.geometry <cpfkit.symbolic.curve.CurvePath.geometry>`,
        the CasADi B-spline jet and :func:`~cpfkit.symbolic.curve.geometry_function`.
    samples : int, optional
        Evenly spread parameters per path; the knots and points at relative
        distances 1e-12, 1e-9 and 1e-6 either side of them are added.

    Returns
    -------
    Outcome
        Passed when every relative error, ``|got - ref| / max(|ref|, 1)``, is at
        most :data:`B1_TOL`; the detail gives the largest per quantity.
    """
    worst = {"psi_T": 0.0, "c_c": 0.0, "dc_ds": 0.0, "speed": 0.0}
    where = dict.fromkeys(worst, "")
    counts = []
    for label, path in b1_paths():
        curve = cast(SplineCurve, path.curve)
        tau = _sample_parameters(curve, samples)
        counts.append(f"{label} {tau.size}")
        errors = _errors(evaluate(path, tau), reference_geometry(curve, tau, path.scale))
        for name, e in errors.items():
            if e > worst[name] or not where[name]:
                worst[name], where[name] = e, label
    passed = all(e <= B1_TOL for e in worst.values())
    detail = (f"max rel error c_c {worst['c_c']:.1e} ({where['c_c']}), dc_c/ds "
              f"{worst['dc_ds']:.1e} ({where['dc_ds']}), psi_T {worst['psi_T']:.1e}, |q'| "
              f"{worst['speed']:.1e} (tol {B1_TOL:.0e}) against scipy BSpline derivatives + "
              f"mpmath ({_DIGITS} digits), quintic waypoint splines at {', '.join(counts)} "
              f"parameters, knots included")
    return Outcome(passed, detail)


@claim("B1", "Sec. II", "sampled",
       "the psi_T, |q'|, curvature c_c and dc_c/ds of spline paths as the code evaluates them "
       "(CasADi B-spline jet and geometry_function) agree within 1e-9 relative with scipy's "
       "BSpline derivatives and an independent mpmath formula, for an open and a closed "
       "waypoint spline and a scaled, translated copy (c_c / scale), at and near the knots",
       cost=0.5)
def _check_spline_geometry(ctx: VerifyContext) -> Outcome:
    return spline_geometry_outcome()
