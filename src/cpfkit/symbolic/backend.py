"""The two symbolic engines behind every equation: sympy and CasADi.

The equations of the paper are written once, as Python functions of an
``ops`` argument. :data:`SYMPY` turns them into exact sympy expressions for
proofs; :data:`CASADI` turns them into CasADi SX graphs for numbers, automatic
differentiation and C code. The two differ only where exact algebra and
floating point must differ:

* ``sinc(h) = sin(h)/h``. sympy uses the quotient itself (the proofs hold on
  the dense set h != 0 and extend by continuity, see claim D1). CasADi uses a
  branch-free-at-zero smooth extension: a Taylor series for |h| < 0.05 and
  ``sin(h)`` over a guarded denominator elsewhere, so neither branch ever
  divides by zero and its derivatives at h = 0 are the exact limits.
* ``total_derivative`` is ``sum(diff(e, x_i) * x_i_dot)`` in sympy and a
  forward-mode directional derivative (``jtimes``) in CasADi.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import sympy as sp

__all__ = ["CASADI", "SINC_SERIES_RADIUS", "SYMPY", "Ops"]

#: Below this |h| the CasADi ``sinc`` uses its Taylor series. The first
#: neglected term is h**10 / 11! < 3e-21 there, and above it the quotient
#: and its first derivative lose at most ~1e-15 to cancellation.
SINC_SERIES_RADIUS = 0.05

#: Taylor coefficients (-1)**k / (2k+1)! of sinc, k = 1..4.
_SINC_COEFFICIENTS = (-1 / 6, 1 / 120, -1 / 5040, 1 / 362880)


def _casadi_sinc(h: Any) -> Any:
    h2 = h * h
    # Horner form of 1 - h^2/3! + h^4/5! - h^6/7! + h^8/9! (no divisions).
    series = 0.0
    for c in reversed(_SINC_COEFFICIENTS):
        series = (series + c) * h2
    series = 1 + series
    large = ca.fabs(h) >= SINC_SERIES_RADIUS
    # sin(h) itself (not of the guarded argument), so that it is shared with other sin(h);
    # the quotient comes first so that C compilers see sin h next to a cos h (one sincos).
    return ca.if_else(large, ca.sin(h) / ca.if_else(large, h, 1.0), series)


def _sympy_total_derivative(expr: Any, variables: Sequence[Any], rates: Sequence[Any]) -> Any:
    return sum((sp.diff(expr, x) * xd for x, xd in zip(variables, rates, strict=True)),
               sp.Integer(0))


def _casadi_total_derivative(expr: Any, variables: Sequence[Any], rates: Sequence[Any]) -> Any:
    return ca.jtimes(expr, ca.vertcat(*variables), ca.vertcat(*rates))


def _sympy_substitute(exprs: Sequence[Any], old: Sequence[Any], new: Sequence[Any]
                      ) -> list[Any]:
    rules = dict(zip(old, new, strict=True))
    return [sp.sympify(e).subs(rules, simultaneous=True) for e in exprs]


def _casadi_substitute(exprs: Sequence[Any], old: Sequence[Any], new: Sequence[Any]
                       ) -> list[Any]:
    return ca.substitute([ca.SX(e) for e in exprs], list(old), list(new))


def _sympy_ceil(x: Any) -> Any:
    return sp.ceiling(x)


@dataclass(frozen=True)
class Ops:
    """The elementary functions of one symbolic engine.

    Attributes
    ----------
    name : str
        ``"sympy"`` or ``"casadi"``.
    sin, cos, atan2, sqrt, abs, sign, ceil, sinc, hypot : callable
        Elementary functions; ``sign(0) = 0`` in both engines, and
        ``hypot(x, y) = sqrt(x**2 + y**2)`` (without overflow in CasADi).
    pi : object
        The constant pi (exact in sympy).
    total_derivative : callable
        ``total_derivative(expr, variables, rates)``: the time derivative of
        ``expr`` when each ``variables[i]`` moves at ``rates[i]``.
    symbol : callable, optional
        ``symbol(name)``: a fresh real scalar symbol (a stand-in for a
        subexpression). Only :meth:`PathFollowingLaw.terms` needs it.
    substitute : callable, optional
        ``substitute(exprs, old, new)``: ``exprs`` with the symbols ``old``
        replaced by ``new`` simultaneously (a list).
    """

    name: str
    sin: Any
    cos: Any
    atan2: Any
    sqrt: Any
    abs: Any
    sign: Any
    ceil: Any
    sinc: Any
    hypot: Any
    pi: Any
    total_derivative: Any
    symbol: Any = None
    substitute: Any = None


SYMPY = Ops(
    name="sympy",
    sin=sp.sin,
    cos=sp.cos,
    atan2=sp.atan2,
    sqrt=sp.sqrt,
    abs=sp.Abs,
    sign=sp.sign,
    ceil=_sympy_ceil,
    sinc=lambda h: sp.sin(h) / h,
    hypot=lambda x, y: sp.sqrt(x**2 + y**2),
    pi=sp.pi,
    total_derivative=_sympy_total_derivative,
    symbol=lambda name: sp.Dummy(name, real=True),
    substitute=_sympy_substitute,
)

CASADI = Ops(
    name="casadi",
    sin=ca.sin,
    cos=ca.cos,
    atan2=ca.atan2,
    sqrt=ca.sqrt,
    abs=ca.fabs,
    sign=ca.sign,
    ceil=ca.ceil,
    sinc=_casadi_sinc,
    hypot=ca.hypot,
    pi=ca.pi,
    total_derivative=_casadi_total_derivative,
    symbol=ca.SX.sym,
    substitute=_casadi_substitute,
)
