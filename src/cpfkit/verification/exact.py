"""Exact (sympy) machinery shared by the proofs: symbolic gains, states and a reducer.

:func:`residual` brings an expression that should vanish identically to a
canonical form; a claim holds exactly when that form is the integer 0. The
steps are sound rewrites only: polynomial expansion, clearing of denominators,
product-to-sum trigonometric identities (``fu.TR8``) and ``sqrt(f)`` with ``f``
factored (which sympy simplifies only when a factor is provably positive).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from types import SimpleNamespace
from typing import Any, Literal

import casadi as ca
import sympy as sp
from sympy.simplify.fu import TR8

from cpfkit.symbolic.kinematics import ErrorState

__all__ = [
    "ExactLaw",
    "Sign",
    "casadi_to_sympy",
    "error_state",
    "exact_law",
    "radical_residual",
    "residual",
    "symbolic_gains",
]

Sign = Literal["positive", "negative", "zero", "real"]


def symbolic_gains() -> SimpleNamespace:
    """Gains of Proposition 1 as positive sympy symbols.

    The reductions do not use ``k2 <= 1``; that bound is what keeps the
    square roots in sigma real.
    """
    k1, k2, k3, k4, eps0 = sp.symbols("k1 k2 k3 k4 eps0", positive=True)
    return SimpleNamespace(k1=k1, k2=k2, k3=k3, k4=k4, eps0=eps0)


@dataclass(frozen=True)
class ExactLaw:
    """A law with symbolic parameters for the exact proofs, and how to reduce its expressions.

    Attributes
    ----------
    law : PathFollowingLaw
        The law under test, with any numeric parameter replaced by a symbol.
    gains : SimpleNamespace
        Symbolic gains; for the smooth sigma ``eps0 = delta + gap`` with
        ``delta, gap > 0``, which is exactly its domain ``0 < delta < eps0``.
    reparametrize : callable
        ``reparametrize(expr, y_e)``: ``expr`` in a variable that removes the
        square root ``sqrt(y_e**2 + delta**2)`` of the smooth sigma, applied
        after every derivative has been taken. ``y_e = delta (t**2 - 1)/(2 t)``
        with ``t > 0`` is a bijection onto the reals (``y_e > 0`` iff ``t > 1``)
        with ``sqrt(y_e**2 + delta**2) = delta (t**2 + 1)/(2 t)``, so an
        identity in ``t > 0`` is the identity in ``y_e``. The identity map for
        the paper's law.
    reduce_radicals : callable
        The reducer for identities between radicals of rational functions
        (the derivatives of sigma): :func:`residual` for the paper's law,
        :func:`radical_residual` for the smooth sigma, whose three square roots
        ``residual`` would multiply out into very large expansions.
    """

    law: Any
    gains: SimpleNamespace
    reparametrize: Callable[[Any, Any], Any]
    reduce_radicals: Callable[[Any], Any]


def _same(expr: Any, y_e: Any) -> Any:
    return expr


def exact_law(law: Any) -> ExactLaw:
    """The :class:`ExactLaw` of ``law`` (the paper's law, the smooth sigma, or a mutant of either).

    Examples
    --------
    >>> from cpfkit.symbolic.control_law import SmoothSigmaLaw
    >>> e = exact_law(SmoothSigmaLaw(0.05))
    >>> e.law.width, e.gains.eps0
    (delta, delta + gap)
    """
    gains = symbolic_gains()
    if not hasattr(law, "width"):
        return ExactLaw(law, gains, _same, residual)
    delta, gap, t = sp.symbols("delta gap t", positive=True)
    gains.eps0 = delta + gap

    def reparametrize(expr: Any, y_e: Any) -> Any:
        square = y_e**2 + delta**2
        hypot = delta * (t**2 + 1) / (2 * t)  # sqrt(y_e**2 + delta**2), as t > 0
        expr = sp.sympify(expr).replace(lambda e: e.is_Pow and e.base == square,
                                        lambda e: hypot ** (2 * e.exp))
        return expr.subs(y_e, delta * (t**2 - 1) / (2 * t))

    return ExactLaw(dataclasses.replace(law, width=delta), gains, reparametrize,
                    radical_residual)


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


def radical_residual(expr: Any) -> Any:
    """Canonical form of ``expr`` with its square roots eliminated; ``0`` proves ``expr == 0``.

    Each distinct ``sqrt(R)`` becomes a symbol ``r`` with the one rule
    ``r**2 = R``: after clearing denominators, the numerator is a polynomial
    in the ``r``; every power ``r**k`` is reduced to ``R**(k // 2) r**(k % 2)``,
    and the coefficient of each remaining product of distinct ``r`` must
    vanish as a rational function. Only ``r**2 = R`` is used, so a zero result
    is a proof for every choice of the roots, the principal one included (a
    non-zero one may still be an identity, if the roots are dependent).

    Examples
    --------
    >>> x = sp.Symbol("x", positive=True)
    >>> radical_residual(sp.diff(sp.sqrt(x + 1) * sp.sqrt(x), x)
    ...                  - (2 * x + 1) / (2 * sp.sqrt(x) * sp.sqrt(x + 1)))
    0
    """
    radicals = sorted({p.base for p in sp.sympify(expr).atoms(sp.Pow) if _is_radical(p)},
                      key=sp.default_sort_key)
    roots = [sp.Dummy(f"r{k}") for k in range(len(radicals))]
    base_to_root = dict(zip(radicals, roots, strict=True))
    replaced = sp.sympify(expr).replace(
        lambda e: _is_radical(e) and e.base in base_to_root,
        lambda e: base_to_root[e.base] ** int(2 * e.exp))
    numerator = _cleared_numerator(replaced)
    if numerator == 0 or not roots:
        return numerator
    reduced: dict[tuple[int, ...], Any] = {}
    for monomial, coefficient in sp.Poly(numerator, *roots).terms():
        key = tuple(k % 2 for k in monomial)
        lifted = coefficient
        for radicand, k in zip(radicals, monomial, strict=True):
            lifted = lifted * radicand ** (k // 2)
        reduced[key] = reduced.get(key, 0) + lifted
    for key, coefficient in reduced.items():
        rest = _cleared_numerator(coefficient)
        if rest != 0:
            return rest * sp.Mul(*(r**k for r, k in zip(roots, key, strict=True)))
    return sp.Integer(0)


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


_UNARY = {ca.OP_NEG: lambda x: -x, ca.OP_SIN: sp.sin, ca.OP_COS: sp.cos, ca.OP_SQRT: sp.sqrt,
          ca.OP_SQ: lambda x: x**2, ca.OP_TWICE: lambda x: 2 * x, ca.OP_FABS: sp.Abs,
          ca.OP_SIGN: sp.sign,
          ca.OP_INV: lambda x: 1 / x, ca.OP_ATAN: sp.atan, ca.OP_TAN: sp.tan,
          ca.OP_ASIN: sp.asin, ca.OP_ACOS: sp.acos, ca.OP_EXP: sp.exp, ca.OP_LOG: sp.log,
          ca.OP_CEIL: sp.ceiling, ca.OP_FLOOR: sp.floor, ca.OP_ASSIGN: lambda x: x,
          ca.OP_NOT: lambda x: sp.Piecewise((1, sp.Eq(x, 0)), (0, True))}
_BINARY = {ca.OP_ADD: lambda x, y: x + y, ca.OP_SUB: lambda x, y: x - y,
           ca.OP_MUL: lambda x, y: x * y, ca.OP_DIV: lambda x, y: x / y,
           ca.OP_ATAN2: sp.atan2, ca.OP_HYPOT: lambda x, y: sp.sqrt(x**2 + y**2),
           ca.OP_POW: lambda x, y: x**y, ca.OP_CONSTPOW: lambda x, y: x**y,
           ca.OP_IF_ELSE_ZERO: lambda c, x: sp.Piecewise((x, sp.Ne(c, 0)), (0, True)),
           ca.OP_LE: lambda x, y: sp.Piecewise((1, x <= y), (0, True)),
           ca.OP_LT: lambda x, y: sp.Piecewise((1, x < y), (0, True)),
           ca.OP_EQ: lambda x, y: sp.Piecewise((1, sp.Eq(x, y)), (0, True)),
           ca.OP_NE: lambda x, y: sp.Piecewise((1, sp.Ne(x, y)), (0, True)),
           ca.OP_AND: lambda x, y: sp.Piecewise((1, sp.Ne(x, 0) & sp.Ne(y, 0)), (0, True)),
           ca.OP_OR: lambda x, y: sp.Piecewise((0, sp.Eq(x, 0) & sp.Eq(y, 0)), (1, True)),
           ca.OP_FMIN: sp.Min, ca.OP_FMAX: sp.Max}


def casadi_to_sympy(expressions: list[Any], symbols: dict[str, Any]) -> list[Any]:
    """The scalar CasADi SX ``expressions`` as sympy expressions, operation by operation.

    Every SX symbol they depend on must be in ``symbols`` (name -> sympy
    symbol). Constants become the exact binary rationals that the floats
    store, so the translation adds no rounding. This is how a proof reads the
    CasADi graph that the product evaluates and compiles to C, rather than a
    second rendering of the same equation. An operation without a sympy
    counterpart raises ``NotImplementedError``.

    Examples
    --------
    >>> x = ca.SX.sym("x")
    >>> casadi_to_sympy([ca.sin(x) / 2 + x * x], {"x": sp.Symbol("x")})
    [x**2 + sin(x)/2]
    """
    exprs = [ca.SX(e) for e in expressions]
    inputs = ca.symvar(ca.vertcat(*exprs)) if exprs else []
    fn = ca.Function("to_sympy", inputs, exprs)
    work: dict[int, Any] = {}
    out: list[Any] = [sp.Integer(0)] * len(exprs)
    for k in range(fn.n_instructions()):
        op, dst, src = fn.instruction_id(k), fn.instruction_output(k), fn.instruction_input(k)
        if op == ca.OP_CONST:
            work[dst[0]] = sp.Rational(fn.instruction_constant(k))
        elif op == ca.OP_INPUT:
            work[dst[0]] = symbols[inputs[src[0]].name()]
        elif op == ca.OP_OUTPUT:
            out[dst[0]] = work[src[0]]
        elif op in _UNARY:
            work[dst[0]] = _UNARY[op](work[src[0]])
        elif op in _BINARY:
            work[dst[0]] = _BINARY[op](work[src[0]], work[src[1]])
        else:
            raise NotImplementedError(f"casadi_to_sympy: operation {op} is not translated")
    return out
