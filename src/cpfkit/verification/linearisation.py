"""Claim L1: the path-following loop linearised about the path is Hurwitz (Routh-Hurwitz).

=====  ==========  ==============================================================
id     equation    statement
=====  ==========  ==============================================================
L1     (1)-(4)     the linearisation at the path is Hurwitz for every admissible
                   gain, every speed v != 0 and every curvature c_c
=====  ==========  ==============================================================

The Jacobian is :func:`~cpfkit.symbolic.linearisation.linearisation_function`, the
CasADi graph of the law in use, read back into sympy operation by operation
(:func:`~cpfkit.verification.exact.casadi_to_sympy`), for ``v = u`` and ``v = -u``
with ``u > 0``. Its characteristic polynomial ``lambda^4 + a1 lambda^3 + ... + a4`` is
written with ``g = k2 |v| / eps0`` and ``C = c_c^2``; Routh-Hurwitz asks ``a1, a4 > 0``,
``D2 = a1 a2 - a3 > 0`` and ``D3 = a3 D2 - a1^2 a4 > 0``. Each is shown to be a
polynomial in positive variables whose negative monomials are paid for, two
positive monomials ``p + q >= 2 sqrt(p q)`` at a time (AM-GM, with
``p q = m^2``), by a remainder with no negative coefficient.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import sympy as sp

from cpfkit.symbolic.functions import GAIN_NAMES
from cpfkit.symbolic.linearisation import (
    LINEAR_PARAMETERS,
    linearisation_function,
    rate_floor,
)
from cpfkit.verification.exact import casadi_to_sympy
from cpfkit.verification.registry import Outcome, VerifyContext, claim

__all__ = ["characteristic_polynomial", "check_linearisation", "positive_certificate"]


def _jacobian(law: Any, v_sign: int) -> tuple[sp.Matrix, dict[str, Any]]:
    import casadi as ca

    f = linearisation_function(law)
    sx = {n: ca.SX.sym(n) for n in LINEAR_PARAMETERS}
    J = f(**sx)["J"]
    u = sp.Symbol("u", positive=True)
    symbols = {n: sp.Symbol(n, positive=True) for n in GAIN_NAMES}
    symbols.update(v=v_sign * u, c_c=sp.Symbol("c_c", real=True))
    entries = casadi_to_sympy([J[i, j] for i in range(4) for j in range(4)], symbols)
    matrix = sp.Matrix(4, 4, [sp.simplify(sp.piecewise_fold(e)) for e in entries])
    return matrix, {**symbols, "u": u}


def characteristic_polynomial(law: Any = None, v_sign: int = 1
                              ) -> tuple[list[Any], dict[str, Any]]:
    """``[1, a1, a2, a3, a4]`` of the linearised loop, with ``g = k2 |v|/eps0`` and ``C = c_c^2``.

    Returns the coefficients and the symbols (``u = |v|``, ``g``, ``C`` and the gains).
    """
    matrix, s = _jacobian(law, v_sign)
    lam = sp.Symbol("lambda")
    poly = sp.Poly(sp.expand((lam * sp.eye(4) - matrix).det()), lam)
    g, C = sp.Symbol("g", positive=True), sp.Symbol("C", nonnegative=True)
    coefficients = []
    for c in poly.all_coeffs():
        c = sp.expand(sp.simplify(c.subs(s["k2"], g * s["eps0"] / s["u"])))
        coefficients.append(sp.expand(c.subs(s["c_c"] ** 2, C)))
    return coefficients, {**s, "g": g, "C": C}


def positive_certificate(expr: Any, variables: list[Any]) -> tuple[bool, str]:
    """Whether ``expr`` > 0 for positive ``variables`` (non-negative C), by AM-GM pairs.

    Each negative monomial ``-2 c m`` is paid by two positive monomials ``p, q`` with
    ``p q = m^2`` and coefficients ``a, b``, ``a b >= c^2`` (``a p + b q >= 2 c m``), taken
    from what is left; the remainder must have no negative coefficient and not be 0.
    """
    poly = sp.Poly(sp.expand(expr), *variables)
    terms = {m: sp.Rational(c) for m, c in zip(poly.monoms(), poly.coeffs(), strict=True)}
    budget = {m: c for m, c in terms.items() if c > 0}
    for m, c in sorted(terms.items()):
        if c >= 0:
            continue
        need = -c / 2
        for p in sorted(budget):
            q = tuple(2 * x - y for x, y in zip(m, p, strict=True))
            if q <= p or budget.get(q, 0) <= 0 or min(q) < 0:
                continue
            a, b = budget[p], budget[q]
            if a * b >= need ** 2:
                scale = need / sp.sqrt(a * b)  # use a fraction of both, exactly enough
                budget[p], budget[q] = a - scale * a, b - scale * b
                break
        else:
            monomial = sp.Mul(*(v ** e for v, e in zip(variables, m, strict=True)))
            return False, f"the monomial {c} * {monomial} is not paid for"
    if any(value < 0 for value in budget.values()) or not any(v > 0 for v in budget.values()):
        return False, "the remainder is not positive"
    return True, f"{sum(1 for c in terms.values() if c < 0)} negative monomials paid by AM-GM"


def check_linearisation(law: Any = None, samples: int = 2000, seed: int = 7) -> Outcome:
    """L1: Routh-Hurwitz on the symbolic characteristic polynomial, then the rate floor sampled.

    The Jacobian at the path sees sigma only through sigma(0) = 0, sigma'(0) =
    -sign(v) k2/eps0 and sigma''(0) = 0 (sigma'' enters N times y_e_dot^2, which
    vanishes to second order there), and the smooth sigma has the same three values.
    So for a law with the smooth sigma the exact part is done on the paper's sigma
    with the same terms otherwise, and the sampled part checks that the two
    Jacobians agree to 1e-12 (the smooth sigma's radicals make the exact read-back
    minutes long).
    """
    from cpfkit.symbolic.control_law import PathFollowingLaw

    exact_law = law
    if law is not None and law.sigma_kind == "smooth":
        exact_law = PathFollowingLaw()
    details = []
    for v_sign in (1, -1):
        a, s = characteristic_polynomial(exact_law, v_sign)
        variables = [s["C"], s["g"], s["k1"], s["k3"], s["k4"], s["u"]]
        if any(c.has(s["k2"]) or c.has(s["eps0"]) or c.has(s["c_c"]) for c in a):
            return Outcome(False, f"v {'>' if v_sign > 0 else '<'} 0: the coefficients depend on "
                                  "k2, eps0 or c_c otherwise than through g and C")
        _, a1, a2, a3, a4 = a
        d2 = sp.expand(a1 * a2 - a3)
        d3 = sp.expand(a3 * d2 - a1 ** 2 * a4)
        for name, expr in (("a1", a1), ("a4", a4), ("D2", d2), ("D3", d3)):
            ok, how = positive_certificate(expr, variables)
            if not ok:
                return Outcome(False, f"v {'>' if v_sign > 0 else '<'} 0: {name} = "
                                      f"{str(expr)[:120]} is not shown positive ({how})")
            if name == "D3":
                details.append(how)
    rng = np.random.default_rng(seed)
    f = linearisation_function(law)
    reference = linearisation_function(exact_law)
    worst, apart = np.inf, 0.0
    for _ in range(samples):
        gains = {"k1": rng.uniform(0.1, 5), "k2": rng.uniform(0.05, 1), "k3": rng.uniform(0.1, 5),
                 "k4": rng.uniform(0.1, 5), "eps0": rng.uniform(0.05, 2)}
        if law is not None and law.sigma_kind == "smooth":
            gains["eps0"] = float(law.width) * rng.uniform(1.1, 20)
        v = rng.choice([-1, 1]) * rng.uniform(0.05, 3)
        c_c = rng.uniform(-3, 3)
        J = np.asarray(f(v=v, c_c=c_c, **gains)["J"], dtype=float)
        J0 = np.asarray(reference(v=v, c_c=c_c, **gains)["J"], dtype=float)
        apart = max(apart, float(np.max(np.abs(J - J0)) / max(1.0, float(np.max(np.abs(J0))))))
        rate = -np.max(np.linalg.eigvals(J).real)
        worst = min(worst, rate / rate_floor(v, gains))
    if not apart <= 1e-12:
        return Outcome(False, f"sampled: the Jacobian of the law differs from that of the law "
                              f"proven exactly by {apart:.3g} (relative)")
    if not worst >= 1 - 1e-9:
        return Outcome(False, f"sampled: the local rate falls to {worst:.6g} times "
                              "min(k1, k3, k4, k2 |v|/eps0)")
    return Outcome(True, f"the Jacobian of the law in use at the path (read back from CasADi) has "
                         f"a characteristic polynomial whose Routh-Hurwitz terms a1, a4, D2 and "
                         f"D3 are positive for all gains > 0, v != 0 and c_c (D3: {details[0]}), "
                         f"so the linearisation is Hurwitz; its local rate is at least "
                         f"min(k1, k3, k4, k2 |v|/eps0) at {samples} random points (worst "
                         f"ratio {worst:.4g})")


@claim("L1", "(1)-(4)", "exact+sampled",
       "the path-following loop (1), (3), (4) linearised at the path (x_e = y_e = psi_e = 0, "
       "r = phi, v != 0 held, constant c_c) is Hurwitz for every admissible gain, speed and "
       "curvature, by Routh-Hurwitz on its symbolic characteristic polynomial; its local rate "
       "is at least min(k1, k3, k4, k2 |v| / eps0)", cost=2.0)
def _check_l1(ctx: VerifyContext) -> Outcome:
    return check_linearisation(ctx.law, seed=ctx.seed)
