"""Condition (17) with a margin: every eigenvalue of A_cl (20) with real part below -alpha.

The eigenvalues of A_cl are ``-a`` and the roots of ``lambda^2 + a lambda + b mu``
for ``mu`` in sigma(L11) (claim C2). Shifting ``lambda = z - alpha`` gives

    ``z^2 + p z + q``, with ``p = a - 2 alpha`` and ``q = alpha^2 - a alpha + b mu``,

and the roots ``lambda`` lie left of ``-alpha`` exactly when this quadratic in z
is Hurwitz. By the argument that gives (17) (claim C3, with ``a -> p``,
``b mu -> q``), that holds exactly when ``p > 0`` and

    ``p^2 Re(q) - Im(q)^2 > 0``  (:func:`rate_gap`),

which for ``alpha = 0`` is ``b Re(mu) (a^2 - b Im(mu)^2/Re(mu))``, i.e. (17). The
eigenvalue ``-a`` is left of ``-alpha`` as soon as ``p > 0``. Claim C5 proves all
of this on the functions below, which are the only place it is written.

As a condition on b for given a and alpha, each mu asks
``-Im(mu)^2 b^2 + p^2 Re(mu) b + p^2 alpha (alpha - a) > 0``: an open interval of b
(:func:`b_interval_for_rate`), the intersection over the spectrum.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["CLOSED_INTERVAL_RTOL", "RateMargin", "b_interval_for_rate", "b_interval_of", "b_roots",
           "rate_gap", "rate_margin", "shifted_coefficients"]


def shifted_coefficients(a: Any, b: Any, alpha: Any, mu_re: Any, mu_im: Any
                         ) -> tuple[Any, Any, Any]:
    """``(p, Re q, Im q)`` of ``z^2 + p z + q``, the quadratic of A_cl shifted by ``-alpha``.

    Examples
    --------
    >>> shifted_coefficients(2, 1, 0.25, 1.5, 0.5)
    (1.5, 1.0625, 0.5)
    """
    return (a - 2 * alpha, alpha * alpha - a * alpha + b * mu_re, b * mu_im)


def rate_gap(a: Any, b: Any, alpha: Any, mu_re: Any, mu_im: Any) -> Any:
    """``p^2 Re(q) - Im(q)^2``: with ``p > 0``, both roots are left of ``-alpha`` iff this is > 0.

    Free of divisions, so exact numbers decide it with no rounding.
    """
    p, q_re, q_im = shifted_coefficients(a, b, alpha, mu_re, mu_im)
    return p * p * q_re - q_im * q_im


def b_interval_of(a: Any, alpha: Any, mu_re: Any, mu_im: Any, sqrt: Any = math.sqrt
                  ) -> tuple[Any, Any] | None:
    """The open interval of b > 0 in which :func:`rate_gap` of one mu is > 0 (None if empty).

    With ``p = a - 2 alpha > 0`` and ``c = p^2 alpha (a - alpha) >= 0`` the gap is
    ``-Im(mu)^2 b^2 + p^2 Re(mu) b - c``; for real mu the interval is
    ``(c / (p^2 Re mu), inf)``, else it lies between the two roots of that quadratic.
    Requires ``Re(mu) > 0`` and ``a > 2 alpha >= 0``.

    Examples
    --------
    >>> import sympy as sp  # exact numbers give the exact interval
    >>> b_interval_of(sp.Integer(2), 0, sp.Rational(3, 2), sp.sqrt(3) / 2, sp.sqrt)
    (0, 8)
    """
    p = a - 2 * alpha
    c = p * p * alpha * (a - alpha)
    if mu_im == 0:
        return (c / (p * p * mu_re), math.inf)
    if (p * p * mu_re) ** 2 - 4 * mu_im * mu_im * c <= 0:
        return None
    return b_roots(a, alpha, mu_re, mu_im, sqrt)


def b_roots(a: Any, alpha: Any, mu_re: Any, mu_im: Any, sqrt: Any = math.sqrt
            ) -> tuple[Any, Any]:
    """The two roots in b of :func:`rate_gap` for one complex mu (``Im mu != 0``), smaller first.

    They are real when ``(p^2 Re mu)^2 >= 4 Im(mu)^2 c`` (see :func:`b_interval_of`).
    The smaller is taken as ``c / (Im(mu)^2 big)``, which does not cancel when c is small.
    """
    p = a - 2 * alpha
    c = p * p * alpha * (a - alpha)
    root = sqrt((p * p * mu_re) ** 2 - 4 * mu_im * mu_im * c)
    big = (p * p * mu_re + root) / (2 * mu_im * mu_im)
    return (c / (mu_im * mu_im * big), big)


@dataclass(frozen=True)
class RateMargin:
    """What a target rate alpha asks of b, for a given a and spectrum.

    Attributes
    ----------
    alpha : float
        The target: every eigenvalue of A_cl with real part < -alpha.
    a : float
    b_interval : (float, float) or None
        The open interval of b that meets the target (None: no b does).
    reason : str
        Why no b meets it, or ``""``.
    """

    alpha: float
    a: float
    b_interval: tuple[float, float] | None
    reason: str

    @property
    def feasible(self) -> bool:
        """Whether some b meets the target."""
        return self.b_interval is not None


#: An interval of b whose ends agree to this relative width is taken as empty: where alpha is
#: the best rate that a allows, the two roots of the gap meet (a double root), and float
#: eigenvalues (error ~ 1e-16) split a double root by about sqrt(1e-16) = 1e-8.
CLOSED_INTERVAL_RTOL = 1e-7


def _intersection(l11_mu: np.ndarray, a: float, alpha: float) -> tuple[float, float] | None:
    if not a > 2 * alpha:
        return None
    lo, hi = 0.0, math.inf
    for mu in np.asarray(l11_mu, dtype=np.complex128):
        if not mu.real > 0:
            return None
        piece = b_interval_of(a, alpha, float(mu.real), abs(float(mu.imag)))
        if piece is None:
            return None
        lo, hi = max(lo, piece[0]), min(hi, piece[1])
    return lo, hi


def b_interval_for_rate(l11_mu: np.ndarray, a: float, alpha: float) -> tuple[float, float] | None:
    """The open interval of b for which every eigenvalue of A_cl is left of ``-alpha``.

    ``l11_mu`` are the eigenvalues of L11 (all with ``Re > 0`` when a vertex is
    globally reachable); the interval is the intersection of :func:`b_interval_of`
    over them, or None when it is empty, narrower than
    :data:`CLOSED_INTERVAL_RTOL` (it closes within rounding), or ``a <= 2 alpha``.

    Examples
    --------
    >>> lo, hi = b_interval_for_rate(np.array([1.5 + 0.8660254037844386j,
    ...                                        1.5 - 0.8660254037844386j]), 2.0, 0.25)
    >>> round(lo, 6), round(hi, 6)  # L (21), a = 2: rate 0.25 for 0.3135 < b < 4.1865
    (0.313508, 4.186492)
    >>> b_interval_for_rate(np.array([1.5 + 0.8660254037844386j,
    ...                               1.5 - 0.8660254037844386j]), 2.0, 0.5) is None
    True
    """
    both = _intersection(l11_mu, a, alpha)
    if both is None:
        return None
    lo, hi = both
    return (lo, hi) if hi > lo * (1 + CLOSED_INTERVAL_RTOL) else None


def rate_margin(l11_mu: np.ndarray, a: float, alpha: float) -> RateMargin:
    """:func:`b_interval_for_rate` with the reason when no b meets the target ``alpha``."""
    interval = b_interval_for_rate(l11_mu, a, alpha)
    reason = ""
    if interval is None:
        if not a > 2 * alpha:
            reason = (f"the target needs a > 2 alpha = {2 * alpha:.6g} (the roots of "
                      f"lambda^2 + a lambda + b mu have mean real part -a/2), got a = {a:.6g}")
        elif np.any(np.asarray(l11_mu).real <= 0):
            reason = "no globally reachable vertex: 0 is not a simple eigenvalue of L"
        else:
            both = _intersection(l11_mu, a, alpha)
            if both is not None and both[1] >= both[0]:
                reason = (f"the interval of b is empty: -{alpha:.6g} is the best abscissa "
                          f"a = {a:.6g} allows, reached only on the boundary at "
                          f"b = {both[0]:.6g}; a larger a is needed")
            else:
                reason = (f"no b > 0 puts every eigenvalue left of -{alpha:.6g} with "
                          f"a = {a:.6g}: the complex eigenvalues of L need a larger a")
    return RateMargin(alpha=float(alpha), a=float(a), b_interval=interval, reason=reason)
