"""Certified eigenvalues of one diagonal block of L: exact where it decides, enclosed elsewhere.

LAPACK returns a defective (Jordan) eigenvalue of multiplicity m as m values
spread by about ``eps^(1/m)``: a double real eigenvalue comes back as a complex
pair with an imaginary part of order 1e-8, and condition (17) then sees an
``Im(mu)^2/Re(mu)`` that is not there. Every decision of (17) is therefore
taken on eigenvalues whose nature is proven:

* ``"single"`` - a component of one vertex: the eigenvalue is its out-degree,
  exactly.
* ``"symmetric"`` - a symmetric block (undirected part): every eigenvalue is
  real, a fact of the symmetry; the values come from ``eigvalsh`` with the
  backward-stable bound ``k eps ||L_XX||`` as their radius.
* ``"exact"`` - blocks of at most :data:`EXACT_BLOCK_MAX` vertices whose exact
  characteristic polynomial stays within :data:`EXACT_BLOCK_BITS`: the
  characteristic polynomial over the rationals (sympy ``DomainMatrix``), its
  squarefree factorisation (which gives every multiplicity exactly), and for
  each factor certified root isolation: approximations to
  :data:`ISOLATION_DIGITS` digits (mpmath ``polyroots``, started from LAPACK's
  roots) and the inclusion disks of Smith (1970) and Braess-Hadeler (1973),
  ``|z - z_j| <= d |f(z_j)| / |lc(f) prod_{k != j} (z_j - z_k)|``, inflated by
  the rounding of the coefficients. Their union holds every root, and a
  connected part of m disks holds exactly m roots. When the disks are pairwise
  disjoint, each holds one root; a disk with a real centre is its own mirror
  image, so its one root is real (the roots of a real polynomial come in
  conjugate pairs); a disk that misses the real axis holds a non-real root.
  The radii are then about 1e-40 relative: every eigenvalue is certified,
  real ones are exactly real, and repeated ones are exactly repeated.
* ``"enclosure"`` - larger dense blocks: ``A X = X Lambda + R`` from LAPACK's
  eigenvectors, and Gershgorin's theorem on ``X^-1 A X = Lambda + X^-1 R``
  gives a disk about each computed eigenvalue (radius the row sum of
  ``|X^-1 R|``, inflated by the rounding of that product). Disks that overlap
  form clusters: a cluster of m disks holds m eigenvalues, and one that meets
  the real axis may hold real ones (a Jordan block is such a cluster). This
  bound is computed in floating point, not in interval arithmetic: it is an
  a-posteriori enclosure, and the report says so.

A sink block has one structural zero (Lin's lemma): exactly 0, found exactly
on the exact path and as the smallest modulus elsewhere.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import mpmath
import numpy as np
import scipy.linalg
import sympy as sp
from sympy.polys.matrices import DomainMatrix

from cpfkit._arrays import readonly
from cpfkit.limits import EXACT_BLOCK_BITS, EXACT_BLOCK_MAX, ISOLATION_DIGITS

__all__ = ["EXACT_BLOCK_BITS", "EXACT_BLOCK_MAX", "ISOLATION_DIGITS", "BlockEigenvalues",
           "Factor", "block_eigenvalues_certified", "clusters", "exact_charpoly",
           "isolate_roots", "ratio_bounds"]

_EPS = float(np.finfo(np.float64).eps)


@dataclass(frozen=True)
class Factor:
    """One squarefree factor of a block's characteristic polynomial (exact path).

    Attributes
    ----------
    coefficients : tuple of Fraction
        Leading first; the factor has simple roots, none of them 0.
    multiplicity : int
        Its power in the characteristic polynomial.
    scale : Fraction
        A power of two: the eigenvalues are ``scale`` times the roots.
    """

    coefficients: tuple[Fraction, ...]
    multiplicity: int
    scale: Fraction = Fraction(1)


@dataclass(frozen=True)
class BlockEigenvalues:
    """The eigenvalues of one diagonal block with what is proven about each (read-only arrays).

    Attributes
    ----------
    values : numpy.ndarray of complex, shape (k,)
        The eigenvalues; those proven real have an imaginary part of exactly 0.
    radius : numpy.ndarray of float, shape (k,)
        Each eigenvalue lies within this distance of its value (for a cluster:
        every eigenvalue of the cluster lies in the union of its disks).
    real : numpy.ndarray of bool, shape (k,)
        Proven real.
    zero : numpy.ndarray of bool, shape (k,)
        The structural zero of a sink block (exactly 0).
    cluster : numpy.ndarray of int, shape (k,)
        Eigenvalues whose disks overlap share a label; a label of its own
        means the disk holds that one eigenvalue alone.
    method : str
        ``"single"``, ``"symmetric"``, ``"exact"`` or ``"enclosure"``.
    factors : tuple of Factor
        Exact path only: the squarefree factors of the characteristic
        polynomial without its structural zero (they decide (17) exactly).
    note : str
        Why the exact path was not taken, or why the isolation fell short ("" if neither).
    precise : numpy.ndarray of object, shape (k,)
        Exact path: each eigenvalue as an mpmath number to the isolation's
        digits (so that quantities computed from it round once); None elsewhere.
    """

    values: np.ndarray
    radius: np.ndarray
    real: np.ndarray
    zero: np.ndarray
    cluster: np.ndarray
    method: str
    factors: tuple[Factor, ...] = ()
    note: str = ""
    precise: np.ndarray | None = None

    @property
    def isolated(self) -> np.ndarray:
        """Whether each eigenvalue's disk holds it alone (so its value is certified)."""
        counts = np.bincount(self.cluster, minlength=self.cluster.size)
        return counts[self.cluster] == 1

    @property
    def exact(self) -> bool:
        """Whether the eigenvalues are decided exactly (their number, multiplicity and
        realness proven, each to within its tiny radius)."""
        return self.method in ("single", "exact") or (
            self.method == "symmetric")


def _fraction_rows(block: list[list[Fraction]]) -> DomainMatrix:
    k = len(block)
    return DomainMatrix([[sp.QQ(x.numerator, x.denominator) for x in row] for row in block],
                        (k, k), sp.QQ)


def exact_charpoly(block: list[list[Fraction]]) -> tuple[Fraction, ...]:
    """The characteristic polynomial ``det(mu I - B)`` of a rational matrix, leading first.

    Examples
    --------
    >>> exact_charpoly([[Fraction(1), Fraction(-1)], [Fraction(-1), Fraction(1)]])
    (Fraction(1, 1), Fraction(-2, 1), Fraction(0, 1))
    """
    return tuple(Fraction(int(c.numerator), int(c.denominator))
                 for c in _fraction_rows(block).charpoly())


def _mp_coefficients(coefficients: tuple[Fraction, ...]) -> list[mpmath.mpf]:
    return [mpmath.mpf(c.numerator) / c.denominator for c in coefficients]


def isolate_roots(coefficients: tuple[Fraction, ...], digits: int = ISOLATION_DIGITS,
                  guesses: np.ndarray | None = None
                  ) -> tuple[list[mpmath.mpc], list[mpmath.mpf], bool] | None:
    """Certified isolation of the simple roots of a rational polynomial (leading first).

    ``guesses`` (LAPACK's eigenvalues of the matrix, say) start Newton's method:
    the roots of a characteristic polynomial are far worse conditioned in its
    coefficients than in the matrix, so ``numpy.roots`` of the polynomial is the
    second choice and mpmath's ``polyroots`` the third.

    Returns the approximations (conjugate pairs exactly conjugate, real roots
    with a zero imaginary part), the inclusion radii, and whether the disks
    isolate the roots (pairwise disjoint, the non-real ones off the real
    axis, each radius at most ``2^-60 |z|``), or None when the
    iterations do not converge.

    Examples
    --------
    >>> z, r, ok = isolate_roots((Fraction(1), Fraction(0), Fraction(-2)))  # mu^2 - 2
    >>> ok, [float(x.real) for x in z], float(max(r)) < 1e-18
    (True, [-1.4142135623730951, 1.4142135623730951], True)
    """
    d = len(coefficients) - 1
    if d == 1:
        root = -coefficients[1] / coefficients[0]
        with mpmath.workdps(digits + 10):  # the division rounds by 10^-(digits + 9) at most
            value = mpmath.mpf(root.numerator) / root.denominator
            return [mpmath.mpc(value)], [abs(value) * mpmath.mpf(10) ** (-(digits + 8))], True
    with mpmath.workdps(digits + 10):
        coeffs = _mp_coefficients(coefficients)
        floats = [float(c) for c in coeffs]  # mpmath: beyond the range gives +-inf, tiny 0
        if all(math.isfinite(c) for c in floats) and floats[0] != 0:
            with np.errstate(all="ignore"):
                start = np.roots(floats)
            if not np.all(np.isfinite(start)) or start.size != d:
                start = np.exp(2j * np.pi * (np.arange(d) + 0.25) / d)
        else:
            start = np.exp(2j * np.pi * (np.arange(d) + 0.25) / d)
        roots = None
        if guesses is not None:  # Newton from the matrix's own eigenvalues, kept when distinct
            found = _newton_each([mpmath.mpc(complex(z)) for z in guesses], coeffs, digits)
            roots = found if len(found) == d else None
        if roots is None:
            roots = _newton([mpmath.mpc(complex(z)) for z in start], coeffs, digits)
        if roots is None:  # Newton did not settle: mpmath's own simultaneous iteration
            try:
                roots = mpmath.polyroots(coeffs, maxsteps=200, extraprec=4 * digits,
                                         roots_init=[mpmath.mpc(complex(z)) for z in start])
            except mpmath.libmp.NoConvergence:
                return None
            roots = [mpmath.mpc(z) for z in roots]
        tol = mpmath.mpf(10) ** (-(digits // 2))
        # the roots of a real polynomial come in conjugate pairs: make the approximations so
        real = [z for z in roots if abs(z.imag) <= tol * max(1, abs(z))]
        upper = sorted((z for z in roots if z.imag > tol * max(1, abs(z))),
                       key=lambda z: (z.real, z.imag))
        lower = [z for z in roots if z.imag < -tol * max(1, abs(z))]
        if len(upper) != len(lower):
            return None
        pairs = []
        for z in upper:
            partner = min(lower, key=lambda w: abs(w - mpmath.conj(z)))
            lower.remove(partner)
            pairs.append((z + mpmath.conj(partner)) / 2)
        centres = sorted((mpmath.mpc(z.real, 0) for z in real), key=lambda z: z.real)
        for z in pairs:
            centres += [z, mpmath.conj(z)]
        # rounding of the coefficients: |f(z) - f~(z)| <= 10^-(digits+9) sum |c_i| |z|^(d-i)
        rel = mpmath.mpf(10) ** (-(digits + 9))
        radii = []
        for j, z in enumerate(centres):
            den = abs(coeffs[0])
            for k, w in enumerate(centres):
                if k != j:
                    den *= abs(z - w)
            if den == 0:
                return None
            az = abs(z)
            slack = rel * sum(abs(c) * az ** (d - i) for i, c in enumerate(coeffs))
            radii.append(2 * d * (abs(mpmath.polyval(coeffs, z)) + slack) / den)
        ok = all(abs(centres[j].imag) > radii[j] for j in range(len(real), d))
        ok = ok and all(abs(centres[j] - centres[k]) > radii[j] + radii[k]
                        for j in range(d) for k in range(j + 1, d))
        # and as tight as the float values reported: radius <= 2^-60 |z|
        ok = ok and all(r <= mpmath.mpf(2) ** -60 * abs(z)
                        for z, r in zip(centres, radii, strict=True))
        return centres, radii, ok


def _newton(start: list[mpmath.mpc], coeffs: list[mpmath.mpf], digits: int
            ) -> list[mpmath.mpc] | None:
    """Polish each root by Newton's method until its steps stop shrinking (the rounding level
    of the evaluation); None when a root does not reach ``digits / 2`` digits in 12 steps.
    The inclusion disks, not this iteration, certify the result."""
    good = mpmath.mpf(10) ** (-(digits // 2))
    out = []
    for z in start:
        last = mpmath.inf
        for _ in range(12):
            f, df = mpmath.polyval(coeffs, z, derivative=True)
            if df == 0:
                return None
            step = abs(f / df)
            if step >= last / 2 and last <= good * max(1, abs(z)):
                break
            z -= f / df
            last = step
        if not last <= good * max(1, abs(z)):
            return None
        out.append(z)
    return out


def _newton_each(start: list[mpmath.mpc], coeffs: list[mpmath.mpf], digits: int
                 ) -> list[mpmath.mpc]:
    """Newton's method from each start; the distinct limits (up to 10^-(digits/2) relative)."""
    good = mpmath.mpf(10) ** (-(digits // 2))
    out: list[mpmath.mpc] = []
    for z in start:
        polished = _newton([z], coeffs, digits)
        if polished is None:
            continue
        w = polished[0]
        if all(abs(w - u) > 4 * good * max(1, abs(u)) for u in out):
            out.append(w)
    return out


def _float_centre(z: mpmath.mpc, r: mpmath.mpf) -> tuple[complex, float]:
    """The float value of a root and a radius about it that still holds the root."""
    value = complex(float(z.real), float(z.imag))  # mpmath rounds beyond the range to +-inf
    if not (math.isfinite(value.real) and math.isfinite(value.imag)):
        return value, math.inf
    with mpmath.workprec(max(mpmath.mp.prec, 256)):
        spread = abs(z - mpmath.mpc(value.real, value.imag)) + r
    return value, min(float(spread) * (1 + 4 * _EPS) + (5e-324 if spread > 0 else 0.0),
                      math.inf)


def clusters(values: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """Label the eigenvalues whose disks overlap (connected parts of the union), 0-based.

    Examples
    --------
    >>> clusters(np.array([0, 1e-9j, 1.0]), np.array([1e-8, 1e-8, 1e-8])).tolist()
    [0, 0, 1]
    """
    from scipy.sparse import coo_array
    from scipy.sparse.csgraph import connected_components

    k = values.size
    if k == 0:
        return np.zeros(0, dtype=np.int64)
    order = np.argsort(values.real, kind="stable")
    v, r = values[order], radius[order]
    rows, cols = [], []
    reach = np.max(r) * 2 if np.all(np.isfinite(r)) else np.inf
    for i in range(k):  # sweep by the real part: only neighbours within 2 max(r) can overlap
        hi = np.searchsorted(v.real, v.real[i] + reach, side="right") if np.isfinite(reach) else k
        j = np.arange(i + 1, hi)
        hit = j[np.abs(v[j] - v[i]) <= r[j] + r[i]]
        rows += [i] * hit.size
        cols += hit.tolist()
    graph = coo_array((np.ones(len(rows)), (rows, cols)), shape=(k, k))
    _, labels = connected_components(graph, directed=False)
    out = np.empty(k, dtype=np.int64)
    out[order] = labels
    return out


def _result(values: np.ndarray, radius: np.ndarray, real: np.ndarray, zero: np.ndarray,
            method: str, factors: tuple[Factor, ...] = (), note: str = "",
            precise: list[Any] | None = None) -> BlockEigenvalues:
    values = np.asarray(values, dtype=np.complex128)
    values = np.where(real, values.real + 0j, values)
    radius = np.asarray(radius, dtype=np.float64)
    fine = np.empty(values.size, dtype=object)
    fine[:] = precise if precise is not None else [None] * values.size
    fine.flags.writeable = False
    return BlockEigenvalues(readonly(values), readonly(radius), readonly(real, dtype=bool),
                            readonly(zero, dtype=bool), readonly(clusters(values, radius)),
                            method, factors, note, fine)


def _exact_path(exact_block: list[list[Fraction]], sink: bool, guesses: np.ndarray | None
                ) -> BlockEigenvalues | str:
    k = len(exact_block)
    bits = sum(x.numerator.bit_length() + x.denominator.bit_length()
               for row in exact_block for x in row if x)
    if k * bits > EXACT_BLOCK_BITS:
        return (f"exact path skipped: {k} x {bits} bits of entries > {EXACT_BLOCK_BITS:.0e}")
    # scale by a power of two so that the largest entry is about 1: exact, and it keeps the
    # coefficients of the characteristic polynomial within the range of floats
    exponent = max((x.numerator.bit_length() - x.denominator.bit_length()
                    for row in exact_block for x in row if x), default=0)
    scale = Fraction(2) ** exponent
    p = exact_charpoly([[x / scale for x in row] for row in exact_block])
    x = sp.Symbol("mu")
    zeros = 0
    while p[-1] == 0:
        zeros += 1
        p = p[:-1]
    if zeros != int(sink):  # rounded float entries: the block is not exactly a Laplacian block
        return (f"exact path skipped: the rational block has {zeros} zero eigenvalues, "
                f"not {int(sink)} (its float entries are rounded)")
    poly = sp.Poly([sp.Rational(c.numerator, c.denominator) for c in p], x, domain=sp.QQ)
    values: list[complex] = [0j] * zeros
    precise: list[Any] = [None] * zeros
    radius: list[float] = [0.0] * zeros
    real: list[bool] = [True] * zeros
    zero: list[bool] = [True] * zeros
    factors = []
    for factor, multiplicity in poly.sqf_list()[1]:
        coeffs = tuple(Fraction(int(c.p), int(c.q)) for c in factor.all_coeffs())
        factors.append(Factor(coeffs, int(multiplicity), scale))
        found = None
        for digits in (ISOLATION_DIGITS, 2 * ISOLATION_DIGITS, 4 * ISOLATION_DIGITS):
            found = isolate_roots(coeffs, digits,
                                  None if guesses is None else guesses / float(scale))
            if found is not None and found[2]:
                break
        if found is None or not found[2]:
            return (f"root isolation of a degree-{len(coeffs) - 1} factor failed at "
                    f"{4 * ISOLATION_DIGITS} digits")
        for z, r in zip(found[0], found[1], strict=True):
            with mpmath.workprec(512):
                fine = z * scale
                value, rad = _float_centre(fine, r * scale)
            is_real = z.imag == 0
            values += [value] * int(multiplicity)
            precise += [fine] * int(multiplicity)
            radius += [rad] * int(multiplicity)
            real += [is_real] * int(multiplicity)
            zero += [False] * int(multiplicity)
    return _result(np.array(values), np.array(radius), np.array(real), np.array(zero), "exact",
                   tuple(factors), precise=precise)


def _enclosure_path(block: np.ndarray, sink: bool, note: str) -> BlockEigenvalues:
    k = block.shape[0]
    lam, X = scipy.linalg.eig(block, check_finite=False)
    R = block @ X - X * lam
    # rounding of the product A X - X Lambda: |fl - exact| <= gamma_(k+1) (|A| |X| + |X| |Lambda|)
    gamma = (k + 1) * _EPS / (1 - (k + 1) * _EPS)
    bound = gamma * (np.abs(block) @ np.abs(X) + np.abs(X) * np.abs(lam))
    try:
        Xinv = np.linalg.inv(X)
        cond = np.linalg.norm(Xinv, 1) * np.linalg.norm(X, 1)
    except np.linalg.LinAlgError:
        Xinv, cond = None, math.inf
    if Xinv is None or not math.isfinite(cond) or cond * _EPS * k >= 0.5:
        radius = np.full(k, math.inf)
    else:
        G = np.abs(Xinv) @ (np.abs(R) + bound)
        # X^-1 itself is computed: its error is about k eps cond(X) relative
        radius = G.sum(axis=1) * (1 + 4 * k * _EPS * cond) + 4 * k * _EPS * np.abs(lam)
    real = (lam.imag == 0) & (radius < np.inf)
    zero = np.zeros(k, dtype=bool)
    if sink:
        zero[int(np.argmin(np.abs(lam)))] = True
        lam = np.where(zero, 0.0, lam)
        real = real | zero
    labels = clusters(np.asarray(lam, dtype=np.complex128), radius)
    alone = np.bincount(labels, minlength=k)[labels] == 1
    # a lone disk with a real centre is its own mirror image: its one eigenvalue is real
    real = real & (alone | zero)
    return _result(lam, radius, real, zero, "enclosure", note=note)


def block_eigenvalues_certified(block: np.ndarray, sink: bool,
                                exact_block: list[list[Fraction]] | None = None,
                                exact: bool = True) -> BlockEigenvalues:
    """The eigenvalues of one strongly connected diagonal block of L, certified.

    Parameters
    ----------
    block : numpy.ndarray, shape (k, k)
        ``L_XX`` in float64 (full out-degree on the diagonal).
    sink : bool
        Whether no arc leaves the component (then one eigenvalue is exactly 0).
    exact_block : list of list of Fraction, optional
        The same block in exact rationals; without it the float entries are
        taken as the binary rationals they store.
    exact : bool, optional
        False: skip the exact path (the enclosure is far cheaper; a caller
        whose decision it leaves open asks again with True).

    Examples
    --------
    A Jordan block: the double eigenvalue 1 of this 3-vehicle sink block is
    proven real and double (LAPACK splits it into a complex pair).

    >>> B = np.array([[1.0, -1.0, 0.0], [0.0, 1.0, -1.0], [-1.0, -1.0, 2.0]])
    >>> e = block_eigenvalues_certified(B, sink=True)
    >>> e.method, e.values.tolist(), e.real.tolist()
    ('exact', [0j, (2+0j), (2+0j)], [True, True, True])
    """
    k = block.shape[0]
    if k == 1:
        value = 0.0 if sink else float(block[0, 0])
        return _result(np.array([value]), np.zeros(1), np.ones(1, dtype=bool),
                       np.array([sink]), "single")
    if np.array_equal(block, block.T):
        values = np.linalg.eigvalsh(block)
        radius = np.full(k, k * _EPS * float(np.max(np.abs(values))) * 4)
        zero = np.zeros(k, dtype=bool)
        if sink:
            zero[int(np.argmin(np.abs(values)))] = True
            values = np.where(zero, 0.0, values)
        return _result(values, radius, np.ones(k, dtype=bool), zero, "symmetric")
    note = ""
    if not exact:
        note = "exact path not asked for"
    elif k <= EXACT_BLOCK_MAX:
        if exact_block is None:
            exact_block = [[Fraction(float(x)) for x in row] for row in block]
        with np.errstate(all="ignore"):
            guesses = np.linalg.eigvals(block)
        if not np.all(np.isfinite(guesses)):
            guesses = None
        found = _exact_path(exact_block, sink, guesses)
        if isinstance(found, BlockEigenvalues):
            return found
        note = found
    else:
        note = f"exact path skipped: block of {k} > {EXACT_BLOCK_MAX} vehicles"
    return _enclosure_path(np.asarray(block, dtype=np.float64), sink, note)


def ratio_bounds(values: np.ndarray, radius: np.ndarray, real: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Bounds on ``Im(mu)^2 / Re(mu)`` (the term of (17)) over each eigenvalue's disk.

    A proven-real eigenvalue gives exactly 0 (its real part is > 0 off the
    structural zero: the block is an M-matrix). A disk that reaches
    ``Re <= 0`` gives ``inf`` as its upper bound; one that meets the real axis
    gives 0 as its lower bound.

    Examples
    --------
    >>> lo, hi = ratio_bounds(np.array([1 + 1j, 2.0, 1 + 1j]), np.array([0.0, 0.1, 0.5]),
    ...                       np.array([False, True, False]))
    >>> bool(lo[0] <= 1.0 <= hi[0]), bool(hi[0] - lo[0] < 1e-14)
    (True, True)
    >>> lo[1:].round(12).tolist(), hi[1:].round(12).tolist()  # 0.5^2/1.5 and 1.5^2/0.5
    ([0.0, 0.166666666667], [0.0, 4.5])
    """
    values = np.asarray(values, dtype=np.complex128)
    re, im, r = values.real, np.abs(values.imag), np.asarray(radius, dtype=np.float64)
    lo = np.zeros(values.size)
    hi = np.full(values.size, np.inf)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        away = im > r
        num_lo = np.where(away, im - r, 0.0)
        lo = np.where(np.isfinite(r) & (re + r > 0), (num_lo / (re + r)) * num_lo, 0.0)
        pos = re - r > 0
        hi = np.where(pos & np.isfinite(r), ((im + r) / np.where(pos, re - r, 1.0)) * (im + r),
                      np.inf)
    # the rounding of these few operations: 4 eps relative each way
    lo = np.where(real, 0.0, lo * (1 - 4 * _EPS))
    hi = np.where(real, 0.0, hi * (1 + 4 * _EPS))
    return lo, hi
