"""Exact (sympy) machinery shared by the proofs: symbolic gains, states and a reducer.

:func:`residual` brings an expression that should vanish identically to a
canonical form; a claim holds exactly when that form is the integer 0. The
steps are sound rewrites only: polynomial expansion, clearing of denominators,
product-to-sum trigonometric identities (``fu.TR8``) and ``sqrt(f)`` with ``f``
factored (which sympy simplifies only when a factor is provably positive).
"""

from __future__ import annotations

from functools import lru_cache
from types import SimpleNamespace
from typing import Any, Literal

import sympy as sp
from sympy.simplify.fu import TR8

from cpfkit.symbolic.kinematics import ErrorState

__all__ = ["Sign", "error_state", "residual", "symbolic_gains"]

Sign = Literal["positive", "negative", "zero", "real"]


def symbolic_gains() -> SimpleNamespace:
    """Gains of Proposition 1 as positive sympy symbols.

    The reductions do not use ``k2 <= 1``; that bound is what keeps the
    square roots in sigma real.
    """
    k1, k2, k3, k4, eps0 = sp.symbols("k1 k2 k3 k4 eps0", positive=True)
    return SimpleNamespace(k1=k1, k2=k2, k3=k3, k4=k4, eps0=eps0)


def _signed_symbol(name: str, sign: Sign) -> sp.Symbol:
    if sign in ("positive", "negative"):
        return sp.Symbol(name, **{sign: True})
    return sp.Symbol(name, real=True)


def error_state(v_sign: Sign = "real", y_sign: Sign = "real") -> ErrorState:
    """Symbols of a robot's path-frame state, with optional signs of v and y_e.

    ``"zero"`` gives a real symbol; the caller substitutes 0 after
    differentiating.
    """
    x_e, psi_e, r, s = sp.symbols("x_e psi_e r s", real=True)
    return ErrorState(x_e, _signed_symbol("y_e", y_sign), psi_e,
                      _signed_symbol("v", v_sign), r, s)


@lru_cache(maxsize=4096)
def _factored_radical(radical: Any) -> Any:
    # The same few radicands recur hundreds of times in one expression and across the
    # sign cases of a proof; factoring each once is most of what the reduction costs.
    return sp.sqrt(sp.factor(radical.base)) ** radical.exp.p


def _is_radical(e: Any) -> bool:
    return bool(e.is_Pow and e.exp.is_Rational and e.exp.q == 2)


def _factored_radicals(expr: Any) -> Any:
    return expr.replace(_is_radical, _factored_radical)


def _cleared_numerator(expr: Any) -> Any:
    numerator, _ = sp.fraction(sp.together(expr))
    return sp.expand(numerator)


def residual(expr: Any) -> Any:
    """Canonical form of ``expr``; it is ``0`` exactly when the reduction proves ``expr == 0``.

    The cheap rewrites come first: expansion, then, when ``expr`` holds no
    square root, clearing denominators (all that an identity of rational
    functions of the trigonometric terms needs). Only if those leave a
    remainder are the product-to-sum identities applied and the radicands
    factored, before the denominators are cleared again.

    Examples
    --------
    >>> a, b = sp.symbols("a b", real=True)
    >>> residual(2 * sp.cos((a + b) / 2) * sp.sin((a - b) / 2) - (sp.sin(a) - sp.sin(b)))
    0
    >>> residual(sp.sin(a) - a) != 0
    True
    """
    out = sp.expand(expr)
    if out == 0:
        return sp.Integer(0)
    if not any(_is_radical(p) for p in out.atoms(sp.Pow)) and _cleared_numerator(out) == 0:
        return sp.Integer(0)
    out = _factored_radicals(sp.expand(TR8(out)))
    out = sp.expand(out)
    if out == 0:
        return sp.Integer(0)
    return _cleared_numerator(out)
