"""Path geometry: straight lines and circles, parameterised by arc length s.

Conventions (see the README): the path frame {T} at abscissa s has tangent
angle ``psi_T(s)`` and curvature ``c_c(s) = d psi_T / ds``; ``xi`` is the
coordination parameter of Section III with ``R = ds/dxi``.

* Circle about ``c`` of radius ``R``, counter-clockwise:
  ``p(s) = c + R (cos(th0 + s/R), sin(th0 + s/R))``, ``psi_T = th0 + s/R + pi/2``,
  ``c_c = 1/R``, ``xi = s/R``. Clockwise: ``th0 - s/R``, ``psi_T = th0 - s/R - pi/2``,
  ``c_c = -1/R``.
* Line through ``p0`` with heading ``h``: ``p(s) = p0 + s (cos h, sin h)``,
  ``psi_T = h``, ``c_c = 0``, ``xi = s``, ``R = 1``.

Every method takes an :class:`~cpfkit.symbolic.backend.Ops` so that one
definition serves sympy proofs and CasADi code.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import casadi as ca
import numpy as np

from cpfkit._validate import finite_real, positive_finite
from cpfkit.errors import ScenarioError
from cpfkit.symbolic.backend import CASADI, Ops

__all__ = ["Circle", "Line", "Path", "arc_position", "arc_tangent_angle"]


class _ConstantCurvature:
    """Shared geometry of lines and circles: start point, start heading, curvature.

    ``p(s) = p0 + s (cos(h0 + kappa s/2), sin(h0 + kappa s/2)) sinc(kappa s/2)``,
    ``psi_T(s) = h0 + kappa s``, ``c_c = kappa``. This is the exact integral
    of the unit tangent, one formula for both kinds of path, and it has no
    division by kappa, so it stays exact as kappa -> 0.
    """

    def arc(self) -> tuple[float, float, float, float]:
        """Return ``(x0, y0, h0, kappa)``: start point, start heading, curvature."""
        raise NotImplementedError

    def position(self, s: Any, ops: Ops) -> tuple[Any, Any]:
        """Point ``p(s)`` of the path [m]."""
        x0, y0, h0, kappa = self.arc()
        return arc_position(s, x0, y0, h0, kappa, ops)

    def tangent_angle(self, s: Any, ops: Ops) -> Any:
        """Tangent angle ``psi_T(s) = h0 + kappa s`` [rad] (not wrapped)."""
        _, _, h0, kappa = self.arc()
        return arc_tangent_angle(s, h0, kappa)

    def curvature(self, s: Any, ops: Ops) -> Any:
        """Curvature ``c_c(s) = d psi_T / ds`` [1/m]."""
        return self.arc()[3] + 0 * s

    def xi(self, s: Any) -> Any:
        """Coordination parameter ``xi = s / R`` (Section III)."""
        return s / self.radius

    def parameter_at(self, s: float) -> float:
        """The curve parameter at arc length ``s``: s itself (the path is unit speed)."""
        return float(s)

    def points(self, tau: Any) -> tuple[np.ndarray, np.ndarray]:
        """``p(tau)`` [m] at each abscissa (numpy), as :meth:`position` gives it."""
        t = np.asarray(tau, dtype=float)
        x, y = self.position(ca.DM(t.reshape(1, -1)), CASADI)
        return (np.asarray(x, dtype=float).reshape(t.shape),
                np.asarray(y, dtype=float).reshape(t.shape))

    def curvature_at(self, tau: Any) -> np.ndarray:
        """``c_c`` at each abscissa (numpy): the constant curvature."""
        return np.full(np.shape(tau), self.arc()[3])


def arc_position(s: Any, x0: Any, y0: Any, h0: Any, kappa: Any, ops: Ops) -> tuple[Any, Any]:
    """Point at arc length ``s`` of the path with start (x0, y0), heading h0, curvature kappa."""
    half = kappa * s / 2
    chord = s * ops.sinc(half)
    return (x0 + chord * ops.cos(h0 + half), y0 + chord * ops.sin(h0 + half))


def arc_tangent_angle(s: Any, h0: Any, kappa: Any) -> Any:
    """Tangent angle ``psi_T(s) = h0 + kappa s`` [rad] of the same path (not wrapped)."""
    return h0 + kappa * s


@dataclass(frozen=True)
class Line(_ConstantCurvature):
    """Straight line through ``point`` with heading ``heading`` [rad].

    ``p(s) = point + s (cos h, sin h)``, ``c_c = 0``, ``xi = s``, ``R = 1``.

    Examples
    --------
    >>> from cpfkit.symbolic.backend import SYMPY
    >>> Line(point=(0.0, 1.0), heading=0.0).curvature(0, SYMPY)
    0.0
    """

    point: tuple[float, float] = (0.0, 0.0)
    heading: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "point", _point("path.point", self.point))
        object.__setattr__(self, "heading", finite_real("path.heading", self.heading,
                                                        ScenarioError))

    @property
    def radius(self) -> float:
        """``R = ds/dxi`` (1 for a line, so ``xi = s``)."""
        return 1.0

    def arc(self) -> tuple[float, float, float, float]:
        """Return ``(x0, y0, h0, kappa)`` with ``kappa = 0``."""
        return (self.point[0], self.point[1], self.heading, 0.0)


@dataclass(frozen=True)
class Circle(_ConstantCurvature):
    """Circle about ``center`` of radius ``radius`` [m].

    Parameters
    ----------
    center : (float, float)
        Centre [m].
    radius : float
        Radius R > 0 [m]; also ``R = ds/dxi``.
    direction : {"ccw", "cw"}
        Direction of travel; ``c_c = +1/R`` counter-clockwise, ``-1/R`` clockwise.
    start_angle : float
        Polar angle th0 [rad] of ``p(0)`` about the centre.

    Notes
    -----
    Counter-clockwise: ``p(s) = c + R (cos(th0 + s/R), sin(th0 + s/R))`` and
    ``psi_T = th0 + s/R + pi/2``; clockwise: ``th0 - s/R`` and
    ``psi_T = th0 - s/R - pi/2``.

    Examples
    --------
    >>> from cpfkit.symbolic.backend import SYMPY
    >>> Circle(radius=2.0, direction="cw").curvature(0, SYMPY)
    -0.5
    """

    center: tuple[float, float] = (0.0, 0.0)
    radius: float = 1.0
    direction: Literal["ccw", "cw"] = "ccw"
    start_angle: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _point("path.center", self.center))
        object.__setattr__(self, "radius", positive_finite("path.radius", self.radius,
                                                           ScenarioError))
        object.__setattr__(self, "start_angle",
                           finite_real("path.start_angle", self.start_angle, ScenarioError))
        if self.direction not in ("ccw", "cw"):
            raise ScenarioError(
                f"path.direction must be 'ccw' or 'cw', got {self.direction!r}")

    def arc(self) -> tuple[float, float, float, float]:
        """Return ``(x0, y0, h0, kappa)``: ``p(0)``, ``th0 +- pi/2``, ``+-1/R``."""
        turn = 1.0 if self.direction == "ccw" else -1.0
        th0 = self.start_angle
        return (self.center[0] + self.radius * math.cos(th0),
                self.center[1] + self.radius * math.sin(th0),
                th0 + turn * math.pi / 2, turn / self.radius)


Path = Line | Circle


def _point(name: str, value: object) -> tuple[float, float]:
    try:
        items = tuple(value)  # type: ignore[arg-type]
    except TypeError:
        raise ScenarioError(f"{name} must be a pair [x, y], got {value!r}") from None
    if len(items) != 2:
        raise ScenarioError(f"{name} must be a pair [x, y], got {value!r}")
    return (finite_real(f"{name}[0]", items[0], ScenarioError),
            finite_real(f"{name}[1]", items[1], ScenarioError))
