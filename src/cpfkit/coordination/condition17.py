"""Condition (17) of Proposition 2, its admissible gain ranges and its symbolic derivation.

(17): ``a^2 / b > max_{0 != mu in sigma(L)} Im(mu)^2 / Re(mu)``, written once in
:func:`root_condition_ratio` (the eigenvalue's term), :func:`condition17_gap`
(the inequality without division), :func:`b_max_of` and :func:`a_min_of` (its
solutions for b and a). Claim C3 proves those four functions.

For ``Re(mu) > 0`` the two roots of ``lambda^2 + a lambda + b mu`` have negative
real parts exactly when ``a^2 Re(mu) > b Im(mu)^2`` (derived in
:func:`derive_root_condition`, claim C3), so for fixed ``a`` the admissible
``b`` are ``0 < b < b_max = a^2 / max(...)`` and for fixed ``b`` the admissible
``a`` are ``a > a_min = sqrt(b max(...))``. A ``mu != 0`` with ``Re(mu) <= 0``
(impossible for a Laplacian with positive weights, kept for robustness) can
be stabilized by no gains; its ratio is taken as ``inf``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import TYPE_CHECKING, Any

import mpmath
import numpy as np
import sympy as sp

from cpfkit.coordination.closed_loop import quadratic_roots
from cpfkit.coordination.polynomial import closed_loop_factor, hurwitz_exact
from cpfkit.graph.certified import ratio_bounds

if TYPE_CHECKING:
    from cpfkit.graph.certified import Factor
    from cpfkit.graph.spectrum import LaplacianSpectrum

__all__ = [
    "TIGHTNESS_STEP",
    "Condition17",
    "RootConditionDerivation",
    "Tightness",
    "a_min_of",
    "abscissa_sweep",
    "b_max_of",
    "certified_condition17",
    "condition17",
    "condition17_from_rhs",
    "condition17_gap",
    "condition17_margin",
    "condition17_of",
    "derive_root_condition",
    "im2_over_re",
    "root_condition_ratio",
    "tightness",
]

#: Relative step of the tightness check: b_max (1 -/+ TIGHTNESS_STEP).
TIGHTNESS_STEP = 1e-6


def root_condition_ratio(mu_re: Any, mu_im: Any) -> Any:
    """``Im(mu)^2 / Re(mu)`` of one eigenvalue with ``Re(mu) > 0``: its term in (17).

    This is the one place where (17) is written. Everything that decides (17)
    calls it: :func:`im2_over_re` (hence :func:`condition17`, the eigen
    report and the link-failure analysis) and the exact certificate. Claim C3
    proves it, through :func:`condition17_gap`, :func:`b_max_of` and
    :func:`a_min_of`, to be the stability condition of
    ``lambda^2 + a lambda + b mu``. Written as ``(Im/Re) Im``, which works for
    numbers, numpy arrays and sympy expressions and overflows no sooner than
    the result.

    Examples
    --------
    >>> import sympy as sp
    >>> root_condition_ratio(sp.Rational(3, 2), sp.sqrt(3) / 2)  # L (21): mu = 3/2 + i sqrt(3)/2
    1/2
    """
    return (mu_im / mu_re) * mu_im


def condition17_gap(a: Any, b: Any, ratio: Any) -> Any:
    """``a^2 - b ratio``: (17) ``a^2 / b > ratio`` holds exactly when this is > 0 (b > 0).

    Free of divisions, so that exact rationals decide (17) with no rounding.
    """
    return a * a - b * ratio


def b_max_of(a: Any, ratio: Any) -> Any:
    """``a^2 / ratio``: (17) holds for ``0 < b < b_max`` (``ratio > 0``)."""
    return a * (a / ratio)


def a_min_of(b: Any, ratio: Any, sqrt: Any = np.sqrt) -> Any:
    """``sqrt(b ratio)``: (17) holds for ``a > a_min``."""
    return sqrt(b * ratio)


def condition17_margin(a: Any, b: Any, mu_re: Any, mu_im: Any) -> Any:
    """``a^2/b - Im(mu)^2/Re(mu)``: (17) for one eigenvalue holds when this is > 0.

    Examples
    --------
    >>> condition17_margin(2, 1, 1.5, 0.75 ** 0.5)
    3.5
    """
    return condition17_gap(a, b, root_condition_ratio(mu_re, mu_im)) / b


def im2_over_re(mu: np.ndarray) -> np.ndarray:
    """:func:`root_condition_ratio` per eigenvalue: 0 for real ``mu > 0``, ``inf`` if ``Re <= 0``.

    No NaN arises (0/0 cannot occur: real ``mu`` give exactly 0).

    Examples
    --------
    >>> im2_over_re(np.array([1.5 + 0.8660254037844386j, 2.0, -1j])).round(12).tolist()
    [0.5, 0.0, inf]
    """
    mu = np.asarray(mu, dtype=np.complex128)
    re, im = mu.real, mu.imag
    out = np.full(mu.shape, np.inf)
    good = re > 0
    with np.errstate(over="ignore", under="ignore"):
        out[good] = root_condition_ratio(re[good], im[good])
    return out


@dataclass(frozen=True)
class Condition17:
    """Both sides of (17) and the admissible gain ranges.

    Attributes
    ----------
    lhs : float
        ``a^2 / b``.
    rhs : float
        ``max Im(mu)^2 / Re(mu)`` over the nonzero eigenvalues (0 if there is none).
    holds : bool
        ``a^2 / b > rhs`` (strict, decided exactly on the float values).
    b_max : float
        ``a^2 / rhs``: (17) holds for ``0 < b < b_max``; ``inf`` when every mu is real.
    a_min : float
        ``sqrt(b rhs)``: (17) holds for ``a > a_min``.
    critical : complex or None
        An eigenvalue attaining the maximum (None if there is none or all are real).
    rhs_bounds, b_max_bounds : tuple of float or None
        Proven bounds ``(lo, hi)`` on the true rhs and b_max, from the
        eigenvalues' enclosures (None when nothing was certified).
    certified : bool
        Whether ``holds`` is proven: by the enclosures, or in rational
        arithmetic (Routh-Hurwitz on each exact squarefree factor) where they
        do not separate ``a^2/b`` from the rhs. False means ``holds`` is the
        floating-point answer only.
    basis : str
        ``"exact"`` (every eigenvalue decided exactly), ``"enclosure"`` (some
        from floating-point enclosures), ``"sparse"`` (a large block analysed
        by :mod:`cpfkit.coordination.large_block`) or ``"float"`` (no certification).
    """

    lhs: float
    rhs: float
    holds: bool
    b_max: float
    a_min: float
    critical: complex | None
    rhs_bounds: tuple[float, float] | None = None
    b_max_bounds: tuple[float, float] | None = None
    certified: bool = False
    basis: str = "float"


def condition17(nonzero_mu: np.ndarray, a: float, b: float) -> Condition17:
    """Evaluate (17) for the nonzero Laplacian eigenvalues ``nonzero_mu``.

    Examples
    --------
    >>> c = condition17(np.array([1.5 + 0.8660254037844386j, 1.5 - 0.8660254037844386j]), 2, 1)
    >>> c.holds, round(c.rhs, 12), round(c.b_max, 9), round(c.a_min, 12)
    (True, 0.5, 8.0, 0.707106781187)
    """
    ratios = im2_over_re(nonzero_mu)
    rhs = float(np.max(ratios)) if ratios.size else 0.0
    critical = complex(np.asarray(nonzero_mu)[int(np.argmax(ratios))]) if rhs > 0 else None
    return condition17_from_rhs(rhs, a, b, critical)


def condition17_from_rhs(rhs: float, a: float, b: float,
                         critical: complex | None = None) -> Condition17:
    """(17) and the gain ranges from its right-hand side ``rhs = max Im(mu)^2 / Re(mu)``.

    No NaN: overflow gives ``inf``, ``rhs = 0`` gives ``b_max = inf`` and ``a_min = 0``.
    ``holds`` compares ``a^2 > b rhs`` in exact rational arithmetic, so neither
    overflow nor underflow of ``a^2 / b`` can flip it.

    Examples
    --------
    >>> condition17_from_rhs(0.0, 1e200, 1e-200).lhs, condition17_from_rhs(0.0, 1, 1).b_max
    (inf, inf)
    >>> condition17_from_rhs(0.0, 1e-300, 1e300).holds  # a^2/b underflows to 0 but is > 0
    True
    """
    a64, b64 = np.float64(a), np.float64(b)
    with np.errstate(over="ignore", under="ignore"):
        lhs = float(a64 * (a64 / b64))
        b_max = math.inf if rhs == 0 else float(b_max_of(a64, np.float64(rhs)))
        a_min = float(a_min_of(b64, np.float64(rhs)))
    holds = math.isfinite(rhs) and condition17_gap(
        Fraction(float(a)), Fraction(float(b)), Fraction(rhs)) > 0
    return Condition17(lhs, float(rhs), holds, b_max, a_min, critical)


def _b_max_from(a: Fraction, rhs: float) -> float:
    if rhs == 0:
        return math.inf
    if not math.isfinite(rhs):
        return 0.0
    with np.errstate(over="ignore", under="ignore"):
        return float(b_max_of(np.float64(a), np.float64(rhs)))


def certified_condition17(mu: np.ndarray, radius: np.ndarray, real: np.ndarray,
                          exact: np.ndarray, factors: Sequence[Factor], a: Any, b: Any,
                          precise: np.ndarray | None = None) -> Condition17:
    """(17) decided on certified eigenvalues: proven where the enclosures allow, exact elsewhere.

    Parameters
    ----------
    mu, radius, real, exact : numpy.ndarray, shape (k,)
        The nonzero Laplacian eigenvalues, their enclosure radii, whether each
        is proven real, and whether each comes from an exactly decided block
        (:class:`~cpfkit.graph.spectrum.LaplacianSpectrum`).
    factors : sequence of Factor
        The squarefree factors of the exactly decided blocks.
    a, b : float or Fraction
        The gains, taken as the rationals they are.
    precise : numpy.ndarray of object, optional
        The eigenvalues to more digits where known (mpmath numbers or None): the
        rhs is then rounded once from them.

    Notes
    -----
    With ``[lo_j, hi_j]`` the range of :func:`root_condition_ratio` over each
    eigenvalue's disk (0 for a proven-real one), (17) holds when
    ``a^2/b > max hi_j`` and fails when ``a^2/b <= max lo_j``. Between the two,
    an exactly decided block is settled in rational arithmetic: the roots of
    each squarefree factor ``f`` all satisfy (17) exactly when
    ``sum_k f_k (-b)^k (lambda^2 + a lambda)^(m-k)`` is Hurwitz (Routh-Hurwitz,
    claim C3 for each root). An enclosed block between the two is not
    certified, and the result says so.

    Examples
    --------
    The ring (21) exactly on the boundary, a = 1, b = 2 (a^2/b = 1/2 = rhs): (17) fails.

    >>> from cpfkit.graph.digraph import Digraph
    >>> from cpfkit.graph.spectrum import laplacian_spectrum
    >>> s = laplacian_spectrum(Digraph.from_edges([[1, 2], [2, 3], [3, 1]]))
    >>> c = condition17_of(s, 1, 2)
    >>> c.holds, c.certified, c.basis
    (False, True, 'exact')
    """
    mu = np.asarray(mu, dtype=np.complex128)
    exact = np.asarray(exact, dtype=bool)
    ratios = im2_over_re(mu)
    if precise is not None:  # round Im^2/Re once, from the isolated roots' digits
        for k in np.flatnonzero([z is not None and z.imag != 0 for z in precise]).tolist():
            z = precise[k]
            if z.real > 0:
                with mpmath.workprec(max(mpmath.mp.prec, 256)):
                    ratios[k] = float(root_condition_ratio(z.real, abs(z.imag)))
    rhs = float(np.max(ratios)) if ratios.size else 0.0
    critical = complex(mu[int(np.argmax(ratios))]) if rhs > 0 else None
    base = condition17_from_rhs(rhs, a, b, critical)
    lo, hi = ratio_bounds(mu, radius, real)
    A, B = Fraction(a), Fraction(b)
    lhs = A * A / B

    def part(mask: np.ndarray) -> bool | None:
        if not np.any(mask):
            return True
        top, bottom = float(np.max(hi[mask])), float(np.max(lo[mask]))
        if math.isfinite(top) and lhs > Fraction(top):
            return True
        if lhs <= Fraction(bottom):
            return False
        return None

    exact_part = part(exact)
    if exact_part is None:
        exact_part = all(hurwitz_exact(closed_loop_factor(f.coefficients, A, B * f.scale))
                         for f in factors)
    enclosed_part = part(~exact)
    if exact_part is False or enclosed_part is False:
        holds, certified = False, True
    elif enclosed_part is None:
        holds, certified = base.holds, False
    else:
        holds, certified = True, True
    rhs_lo = float(np.max(lo)) if lo.size else 0.0
    rhs_hi = float(np.max(hi)) if hi.size else 0.0
    return Condition17(base.lhs, base.rhs, holds, base.b_max, base.a_min, critical,
                       (rhs_lo, rhs_hi), (_b_max_from(A, rhs_hi), _b_max_from(A, rhs_lo)),
                       certified, "exact" if bool(np.all(exact)) else "enclosure")


def condition17_of(spectrum: LaplacianSpectrum, a: Any, b: Any) -> Condition17:
    """:func:`certified_condition17` on the nonzero eigenvalues of a Laplacian spectrum.

    The large blocks analysed sparsely (``spectrum.large``) bring their own
    verdicts (:class:`~cpfkit.coordination.large_block.LargeBlockAnalysis`): (17) holds
    when it holds on the dense blocks and on each of them; it is certified when
    every part is, or when a certified part fails. The rhs bounds take each
    large block's rhs (a lower bound, up to its residuals) and its Gershgorin
    bound ``rhs_upper``.
    """
    keep = ~spectrum.structural_zero
    large = [c for c, _ in spectrum.large]
    if large:
        keep &= ~np.isin(spectrum.component, large)
    precise = None if spectrum.precise is None else spectrum.precise[keep]
    dense = certified_condition17(spectrum.eigenvalues[keep], spectrum.radius[keep],
                                  spectrum.real[keep], spectrum.exact[keep], spectrum.factors,
                                  a, b, precise)
    if not large:
        return dense
    analyses = [found for _, found in spectrum.large]
    parts = [(dense.holds, dense.certified), *((f.holds, f.certified) for f in analyses)]
    holds = all(h for h, _ in parts)
    certified = all(c for _, c in parts) or any(c and not h for h, c in parts)
    best = max(analyses, key=lambda f: f.rhs)
    rhs, critical = ((best.rhs, best.critical) if best.rhs > dense.rhs
                     else (dense.rhs, dense.critical))
    base = condition17_from_rhs(rhs, a, b, critical)
    lo = max([dense.rhs_bounds[0], *(f.rhs for f in analyses)])
    hi = max([dense.rhs_bounds[1], *(f.rhs_upper for f in analyses)])
    A = Fraction(a)
    return Condition17(base.lhs, base.rhs, holds, base.b_max, base.a_min, critical, (lo, hi),
                       (_b_max_from(A, hi), _b_max_from(A, lo)), certified, "sparse")


def abscissa_sweep(l11_mu: np.ndarray, a: float, b_values: np.ndarray) -> np.ndarray:
    """Spectral abscissa of ``A_cl`` for each ``b`` in ``b_values`` (``a`` fixed).

    Examples
    --------
    >>> abscissa_sweep(np.array([1.0]), 2.0, np.array([0.5, 1.0, 4.0])).round(6).tolist()
    [-0.292893, -1.0, -1.0]
    """
    b_values = np.asarray(b_values, dtype=np.float64)
    out = np.empty(b_values.size)
    for k, b in enumerate(b_values):
        l1, l2 = quadratic_roots(l11_mu, a, float(b))
        parts = [np.array([-float(a)]), l1.real, l2.real]
        out[k] = max(float(np.max(p)) for p in parts if p.size)
    return out


@dataclass(frozen=True)
class Tightness:
    """Spectral abscissa of ``A_cl`` just below and just above ``b_max``.

    (17) is tight when the abscissa is negative at ``b_below`` and positive at
    ``b_above``: the loop loses stability exactly where (17) says.
    """

    b_below: float
    abscissa_below: float
    b_above: float
    abscissa_above: float

    @property
    def tight(self) -> bool:
        """Whether the abscissa changes sign across ``b_max``."""
        return self.abscissa_below < 0.0 < self.abscissa_above


def tightness(l11_mu: np.ndarray, a: float, b_max: float,
              step: float = TIGHTNESS_STEP) -> Tightness | None:
    """Check (17) at ``b_max (1 - step)`` and ``b_max (1 + step)``; None when ``b_max`` is infinite.

    Examples
    --------
    >>> t = tightness(np.array([1.5 + 0.8660254037844386j]), 2.0, 8.0)
    >>> t.tight
    True
    """
    if not math.isfinite(b_max) or b_max <= 0:
        return None
    below, above = b_max * (1 - step), b_max * (1 + step)
    values = abscissa_sweep(l11_mu, a, np.array([below, above]))
    return Tightness(below, float(values[0]), above, float(values[1]))


@dataclass(frozen=True)
class RootConditionDerivation:
    """The symbolic derivation of the root condition behind (17) (claim C3).

    Attributes
    ----------
    symbols : dict
        ``a, b, mu_r`` (positive), ``mu_i`` (real).
    resultant : sympy.Expr
        Eliminant of ``(x + i y)^2 = a^2/4 - b mu`` in ``x = Re z``, where the
        roots are ``-a/2 +- z``; a quadratic in ``t = x^2``.
    quadratic : sympy.Poly
        That quadratic ``f(t)``, monic.
    at_boundary : sympy.Expr
        ``f(a^2/4)``: both roots have negative real part iff ``x^2 < a^2/4``
        iff ``f(a^2/4) > 0`` (``f(0) <= 0`` and ``f`` is a convex quadratic).
    crossing_b : list of sympy.Expr
        The gains ``b > 0`` at which a root lies on the imaginary axis
        (``lambda = i omega`` solved for real ``omega``).
    """

    symbols: dict[str, sp.Symbol]
    resultant: sp.Expr
    quadratic: sp.Poly
    at_boundary: sp.Expr
    crossing_b: list[sp.Expr]


def derive_root_condition() -> RootConditionDerivation:
    """Derive when both roots of ``lambda^2 + a lambda + b mu`` (complex mu) are stable.

    Examples
    --------
    >>> d = derive_root_condition()
    >>> sp.factor(d.at_boundary)
    b*(a**2*mu_r - b*mu_i**2)/4
    """
    a, b, mu_r = sp.symbols("a b mu_r", positive=True)
    mu_i = sp.Symbol("mu_i", real=True)
    x, y, t, omega = sp.symbols("x y t omega", real=True)
    # roots -a/2 +- z with z = x + i y and z^2 = a^2/4 - b (mu_r + i mu_i)
    re_part = x**2 - y**2 - (a**2 / 4 - b * mu_r)
    im_part = 2 * x * y + b * mu_i
    res = sp.expand(sp.resultant(re_part, im_part, y))
    poly_x = sp.Poly(res, x)
    if any(k % 2 for (k,) in poly_x.monoms()):  # pragma: no cover - the eliminant is even
        raise ArithmeticError("the eliminant is not even in x")
    f = sp.Poly(sum(c * t ** (k // 2) for (k,), c in poly_x.terms()), t).monic()
    at_boundary = sp.factor(f.as_expr().subs(t, a**2 / 4))
    lam = sp.I * omega
    p = sp.expand(lam**2 + a * lam + b * (mu_r + sp.I * mu_i))
    solutions = sp.solve([sp.re(p), sp.im(p)], [omega, b], dict=True)
    crossing = [sp.simplify(s[b]) for s in solutions if s[b] != 0]
    return RootConditionDerivation({"a": a, "b": b, "mu_r": mu_r, "mu_i": mu_i}, res, f,
                                   at_boundary, crossing)
