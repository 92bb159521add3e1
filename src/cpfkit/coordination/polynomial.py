"""Exact polynomial tools of Proposition 2: Routh-Hurwitz, and mu -> lambda^2 + a lambda + b mu.

Each ``mu`` of sigma(L11) gives the two closed-loop eigenvalues of A_cl (20)
that solve ``lambda^2 + a lambda + b mu = 0`` (claim C2). For a polynomial
``p(mu) = sum_k c_k mu^(m-k)`` whose roots are some of those ``mu``,
:func:`closed_loop_factor` is ``sum_k c_k (-b)^k s^(m-k)`` with
``s = lambda (lambda + a)``: ``c_0`` times the product of the quadratics over
its roots. Its Routh array (:func:`routh_first_column`) decides in rational
arithmetic whether all those roots lie in the open left half plane.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from fractions import Fraction

__all__ = ["RouthLimitExceeded", "closed_loop_factor", "hurwitz_exact", "polynomial_product",
           "routh_first_column"]


class RouthLimitExceeded(ArithmeticError):
    """The Routh array outgrew its bit limit."""


def polynomial_product(p: Sequence[Fraction], q: Sequence[Fraction]) -> list[Fraction]:
    """Product of two polynomials given by their coefficients, leading first.

    Examples
    --------
    >>> polynomial_product([Fraction(1), Fraction(1)], [Fraction(1), Fraction(-1)])
    [Fraction(1, 1), Fraction(0, 1), Fraction(-1, 1)]
    """
    out = [Fraction(0)] * (len(p) + len(q) - 1)
    for i, x in enumerate(p):
        if x:
            for j, y in enumerate(q):
                out[i + j] += x * y
    return out


def closed_loop_factor(c: Sequence[Fraction], a: Fraction, b: Fraction) -> tuple[Fraction, ...]:
    """``sum_k c_k (-b)^k s^(m-k)``, ``s = lambda^2 + a lambda``, leading coefficient first.

    For ``p(mu) = c_0 prod_j (mu - mu_j)`` this is ``c_0 prod_j (lambda^2 + a lambda + b mu_j)``.

    Examples
    --------
    >>> closed_loop_factor([Fraction(1), Fraction(-1)], Fraction(2), Fraction(1))  # mu = 1
    (Fraction(1, 1), Fraction(2, 1), Fraction(1, 1))
    """
    m = len(c) - 1
    s = [Fraction(1), Fraction(a), Fraction(0)]
    powers = [[Fraction(1)]]
    for _ in range(m):
        powers.append(polynomial_product(powers[-1], s))
    det = [Fraction(0)] * (2 * m + 1)
    for k, ck in enumerate(c):
        term = powers[m - k]
        factor = Fraction(ck) * (-Fraction(b)) ** k
        offset = len(det) - len(term)
        for i, x in enumerate(term):
            det[offset + i] += factor * x
    return tuple(det)


def routh_first_column(coefficients: Sequence[Fraction],
                       bit_limit: float = math.inf) -> tuple[Fraction, ...]:
    """First column of the Routh array of a polynomial (coefficients, leading first).

    The array stops at the first zero pivot (which is then the last entry
    returned): the polynomial is Hurwitz exactly when all ``len(coefficients)``
    entries are returned and all are positive.

    Raises
    ------
    RouthLimitExceeded
        When the entries computed so far hold more than ``bit_limit`` bits.

    Examples
    --------
    >>> routh_first_column([Fraction(1), Fraction(3), Fraction(3), Fraction(1)])  # (s + 1)^3
    (Fraction(1, 1), Fraction(3, 1), Fraction(8, 3), Fraction(1, 1))
    >>> routh_first_column([Fraction(1), Fraction(0), Fraction(1)])  # s^2 + 1
    (Fraction(1, 1), Fraction(0, 1))
    """
    coeffs = [Fraction(c) for c in coefficients]
    if not coeffs or coeffs[0] == 0:
        raise ValueError("the leading coefficient must be nonzero")
    width = (len(coeffs) + 1) // 2
    prev = coeffs[0::2] + [Fraction(0)] * (width - len(coeffs[0::2]))
    cur = coeffs[1::2] + [Fraction(0)] * (width - len(coeffs[1::2]))
    column = [prev[0]]
    bits = 0
    while len(column) < len(coeffs):
        pivot = cur[0]
        column.append(pivot)
        if pivot == 0:
            break
        nxt = [(pivot * prev[i + 1] - prev[0] * cur[i + 1]) / pivot for i in range(width - 1)]
        bits += sum(x.numerator.bit_length() + x.denominator.bit_length() for x in nxt)
        if bits > bit_limit:
            raise RouthLimitExceeded(f"the Routh array exceeded {bit_limit:.3g} bits at row "
                                     f"{len(column)} of {len(coeffs)}")
        prev, cur = cur, [*nxt, Fraction(0)]
    return tuple(column)


def hurwitz_exact(coefficients: Sequence[Fraction], bit_limit: float = math.inf) -> bool:
    """Whether every root of the polynomial lies in the open left half plane (Routh-Hurwitz).

    Examples
    --------
    >>> hurwitz_exact([Fraction(1), Fraction(2), Fraction(1)]), hurwitz_exact([1, 0, 1])
    (True, False)
    """
    column = routh_first_column(coefficients, bit_limit)
    sign = 1 if column[0] > 0 else -1
    return len(column) == len(coefficients) and all(sign * x > 0 for x in column)
