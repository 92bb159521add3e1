"""An exact reference for the Laplacian spectrum, condition (17) and the closed loop.

Independent of cpfkit: it imports nothing from the package. The Laplacian is
built here from the edge list with exact rationals, following the graph
convention (an edge ``[i, j]`` means vehicle i receives xi_j from vehicle j,
``A[i, j] = w``, ``D = diag(out-degree)``, ``L = D - A``).

What is exact, and how
----------------------
* Strongly connected components, sink components and globally reachable
  vertices come from a boolean transitive closure (Warshall).
* In the order of the strongly connected components L is block triangular, so
  its characteristic polynomial is the product of those of the diagonal blocks
  (:func:`full_charpoly` recomputes it from the whole of L, for a check). Each
  block polynomial is factored over Q; every eigenvalue is a root of one
  irreducible factor, held as a sympy ``Rational`` or as an
  :class:`AlgebraicRoot` (the factor and an isolating box from sympy's root
  isolation, the same exact representation as ``CRootOf``). Whether it is
  real is decided by that isolation (real intervals against complex boxes).
  Numbers are evaluated only at the end, to :data:`WORK_DPS` digits (mpmath
  ``polyroots`` on the irreducible factor, each value checked to lie in its box).
* Jordan structure: for an irreducible factor p of multiplicity m the sizes of
  the Jordan blocks of its roots follow from the nullities of ``p(M)^k``,
  ``k = 1..m``, computed with rational Gaussian elimination.
* Condition (17): for the nonreal roots ``mu = x + i y`` of a factor p, the
  ratio ``t = y^2 / x`` is a real root of ``R(t) = res_x(Re p(x + i y),
  Im p(x + i y) / y)`` with ``y^2 = t x`` substituted. The maximum ratio over
  the roots of p is identified as the unique root of one irreducible factor of
  R inside a rational interval of width ``2e-30`` around its 60-digit value
  (Sturm counts make the identification rigorous), so the right-hand side of
  (17) is an exact real algebraic number and ``a^2 / b > rhs`` is decided by
  Sturm counts with the rational ``a^2 / b``.
* Independently, the roots of ``lambda^2 + a lambda + b mu`` over the roots mu
  of p are the roots of ``Q_p(lambda) = b^d p(-(lambda^2 + a lambda) / b)``, a
  polynomial with rational coefficients, whose Hurwitz property is decided by
  the Routh table in exact rationals (root counting in the closed right
  half-plane when the table is singular). The two verdicts must agree.
* The closed loop (20) has the eigenvalues ``-a`` and the roots above for
  ``mu`` in ``sigma(L11)``, the spectrum of L without one zero; it is Hurwitz
  exactly when 0 is a simple eigenvalue of L and (17) holds.

Gains are exact rationals; a float gain stands for the binary rational it stores.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import mpmath
import sympy as sp

__all__ = [
    "WORK_DPS",
    "AlgebraicRoot",
    "Block",
    "Condition",
    "Eigenvalue",
    "FactorData",
    "Graph",
    "LinkFailureRow",
    "Report",
    "Spectrum",
    "classify",
    "condition",
    "factor_data",
    "factorised_charpoly",
    "full_charpoly",
    "jordan_sizes",
    "link_failures",
    "rational",
    "reachability",
    "report",
    "spectral_abscissa",
    "spectrum",
]

#: Working precision (decimal digits) of every evaluation of an exact number.
WORK_DPS = 60
#: Half-width of the rational interval that identifies an exact ratio.
_IDENTIFY = sp.Rational(1, 10**30)

MU = sp.Symbol("mu")
_T = sp.Symbol("t")
_XR = sp.Symbol("x")


# ------------------------------------------------------------------ numbers
def rational(value: Any) -> Fraction:
    """An exact rational from an int, a Fraction, a string ``"p/q"`` or a float.

    A float gives the binary rational it stores.

    Examples
    --------
    >>> rational("3/2"), rational(0.5), rational(2)
    (Fraction(3, 2), Fraction(1, 2), Fraction(2, 1))
    """
    if isinstance(value, bool):
        raise TypeError("a bool is not a number here")
    if isinstance(value, sp.Rational):
        return Fraction(int(value.p), int(value.q))
    if isinstance(value, int | Fraction | str):
        return Fraction(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"not finite: {value!r}")
        return Fraction(value)
    raise TypeError(f"not an exact number: {value!r}")


def _sym(q: Fraction) -> sp.Rational:
    return sp.Rational(q.numerator, q.denominator)


def _mp(q: Fraction) -> mpmath.mpf:
    return mpmath.mpf(q.numerator) / q.denominator


@dataclass(frozen=True)
class AlgebraicRoot:
    """An exact algebraic number: the only root of an irreducible polynomial in a box.

    The boxes are those of ``sympy.Poly.intervals(all=True)``.

    Attributes
    ----------
    coeffs : tuple of int
        The irreducible polynomial, highest degree first.
    low, high : sympy.Expr
        Opposite corners ``ax + i ay`` and ``bx + i by`` of a closed rectangle
        (a real interval when the root is real) that holds this root and no other.
    real : bool
    """

    coeffs: tuple[int, ...]
    low: sp.Expr
    high: sp.Expr
    real: bool

    def __str__(self) -> str:
        poly = sp.Poly(list(self.coeffs), MU).as_expr()
        return f"root of {poly} in [{self.low}, {self.high}]"

    def contains(self, z: mpmath.mpc) -> bool:
        """Whether the evaluated ``z`` lies in the box (with a margin of 1e-40)."""
        eps = mpmath.mpf(10) ** -40
        ax, ay = (_mp(rational(sp.re(self.low))), _mp(rational(sp.im(self.low))))
        bx, by = (_mp(rational(sp.re(self.high))), _mp(rational(sp.im(self.high))))
        return ax - eps <= z.real <= bx + eps and ay - eps <= z.imag <= by + eps


# ------------------------------------------------------------------ graph
@dataclass(frozen=True)
class Graph:
    """A weighted digraph on vehicles 1..n with exact positive weights.

    Attributes
    ----------
    n : int
    edges : tuple of (int, int)
        1-based ``(i, j)``: vehicle i receives from vehicle j; sorted by ``(i, j)``.
    weights : tuple of Fraction
        One per edge, in the same order.
    """

    n: int
    edges: tuple[tuple[int, int], ...]
    weights: tuple[Fraction, ...]

    @classmethod
    def from_edges(cls, edges: Iterable[Sequence[Any]], n: int | None = None) -> Graph:
        """Build from ``[i, j]`` pairs and ``[i, j, w]`` triples (``w`` int, Fraction or str).

        Examples
        --------
        >>> g = Graph.from_edges([[2, 1, "1/2"], [1, 2]])
        >>> g.edges, g.weights
        (((1, 2), (2, 1)), (Fraction(1, 1), Fraction(1, 2)))
        """
        items = []
        for e in edges:
            i, j = int(e[0]), int(e[1])
            w = rational(e[2]) if len(e) == 3 else Fraction(1)
            if i == j or w <= 0:
                raise ValueError(f"bad edge {e!r}")
            items.append(((i, j), w))
        items.sort()
        pairs = tuple(p for p, _ in items)
        if len(set(pairs)) != len(pairs):
            raise ValueError("duplicate edge")
        size = max(max(p) for p in pairs) if n is None else int(n)
        if any(not (1 <= v <= size) for p in pairs for v in p):
            raise ValueError("label out of range")
        return cls(size, pairs, tuple(w for _, w in items))

    def without(self, k: int) -> Graph:
        """The graph with edge ``k`` (in sorted order) removed."""
        return Graph(self.n, self.edges[:k] + self.edges[k + 1:],
                     self.weights[:k] + self.weights[k + 1:])

    def laplacian(self) -> list[list[Fraction]]:
        """``L = D - A`` (out-degree D) as rows of Fractions.

        Examples
        --------
        >>> Graph.from_edges([[1, 2], [2, 3], [3, 1]]).laplacian()[0]
        [Fraction(1, 1), Fraction(-1, 1), Fraction(0, 1)]
        """
        L = [[Fraction(0)] * self.n for _ in range(self.n)]
        for (i, j), w in zip(self.edges, self.weights, strict=True):
            L[i - 1][j - 1] -= w
            L[i - 1][i - 1] += w
        return L


def reachability(graph: Graph) -> list[list[bool]]:
    """``reach[u][v]``: a directed path of edges leads from u to v (u == v included)."""
    n = graph.n
    reach = [[u == v for v in range(n)] for u in range(n)]
    for i, j in graph.edges:
        reach[i - 1][j - 1] = True
    for k in range(n):
        for u in range(n):
            if reach[u][k]:
                row_k, row_u = reach[k], reach[u]
                for v in range(n):
                    if row_k[v]:
                        row_u[v] = True
    return reach


# ------------------------------------------------------------------ rational linear algebra
def _matmul(A: list[list[Fraction]], B: list[list[Fraction]]) -> list[list[Fraction]]:
    cols = list(zip(*B, strict=True))
    return [[sum((a * b for a, b in zip(row, col, strict=True)), Fraction(0)) for col in cols]
            for row in A]


def _rank(M: list[list[Fraction]]) -> int:
    rows = [list(r) for r in M]
    rank, ncols = 0, len(rows[0]) if rows else 0
    for c in range(ncols):
        pivot = next((r for r in range(rank, len(rows)) if rows[r][c] != 0), None)
        if pivot is None:
            continue
        rows[rank], rows[pivot] = rows[pivot], rows[rank]
        p = rows[rank]
        for r in range(len(rows)):
            if r != rank and rows[r][c] != 0:
                f = rows[r][c] / p[c]
                rows[r] = [x - f * y for x, y in zip(rows[r], p, strict=True)]
        rank += 1
    return rank


def _poly_at(coeffs: Sequence[int], M: list[list[Fraction]]) -> list[list[Fraction]]:
    """``p(M)`` by Horner's rule, coefficients highest degree first."""
    n = len(M)
    out = [[Fraction(0)] * n for _ in range(n)]
    for c in coeffs:
        out = _matmul(out, M)
        for i in range(n):
            out[i][i] += c
    return out


def jordan_sizes(M: list[list[Fraction]], factor: Sequence[int], multiplicity: int
                 ) -> tuple[int, ...]:
    """Sizes of the Jordan blocks of each root of the irreducible ``factor`` in ``M``.

    Every conjugate root has the same sizes. ``factor`` holds integer
    coefficients, highest degree first; ``multiplicity`` is its algebraic
    multiplicity in the characteristic polynomial of M.

    Examples
    --------
    >>> F = Fraction
    >>> jordan_sizes([[F(2), F(1)], [F(0), F(2)]], [1, -2], 2)
    (2,)
    >>> jordan_sizes([[F(2), F(0)], [F(0), F(2)]], [1, -2], 2)
    (1, 1)
    """
    n, d = len(M), len(factor) - 1
    pM = _poly_at(factor, M)
    power = [[Fraction(int(i == j)) for j in range(n)] for i in range(n)]
    nullity = [0]
    for _ in range(multiplicity):
        power = _matmul(power, pM)
        nullity.append(n - _rank(power))
    if nullity[-1] != d * multiplicity:
        raise ArithmeticError("the nullities do not reach the algebraic multiplicity")
    at_least = [(nullity[k] - nullity[k - 1]) // d for k in range(1, multiplicity + 1)]
    at_least.append(0)
    sizes: list[int] = []
    for k in range(multiplicity, 0, -1):
        sizes += [k] * (at_least[k - 1] - at_least[k])
    return tuple(sizes)


# ------------------------------------------------------------------ polynomial factors
@dataclass(frozen=True)
class FactorData:
    """One irreducible factor over Q of a characteristic polynomial, and its roots.

    Attributes
    ----------
    coeffs : tuple of int
        Primitive integer coefficients, highest degree first, leading one > 0.
    roots : tuple of sympy.Expr
        Its roots, exact (``Rational`` or :class:`AlgebraicRoot`).
    real : tuple of bool
        Which roots are real (decided by the root isolation).
    values : tuple of mpmath.mpc
        The roots evaluated to :data:`WORK_DPS` digits.
    ratio : sympy.Expr or None
        ``max Im(mu)^2 / Re(mu)`` over its roots, exact (0 when they are all
        real); None for the factor ``mu`` of the zero eigenvalue.
    ratio_value : mpmath.mpf or None
        ``ratio`` evaluated.
    ratio_poly : sympy.Poly or None
        An irreducible polynomial in t of which ``ratio`` is a root (None when
        ``ratio`` is rational).
    ratio_interval : tuple of sympy.Rational or None
        A closed interval holding ``ratio`` and no other root of ``ratio_poly``.
    """

    coeffs: tuple[int, ...]
    roots: tuple[sp.Expr | AlgebraicRoot, ...]
    real: tuple[bool, ...]
    values: tuple[mpmath.mpc, ...]
    ratio: sp.Expr | None
    ratio_value: mpmath.mpf | None
    ratio_poly: sp.Poly | None
    ratio_interval: tuple[sp.Rational, sp.Rational] | None

    @property
    def degree(self) -> int:
        """Degree of the factor."""
        return len(self.coeffs) - 1

    @property
    def is_zero(self) -> bool:
        """Whether this is the factor ``mu`` (the eigenvalue 0)."""
        return self.coeffs == (1, 0)

    def compare(self, q: Fraction) -> int:
        """The exact sign of ``q - ratio`` (``+1``, ``0`` or ``-1``).

        Examples
        --------
        >>> f = factor_data((1, -3, 3))  # mu^2 - 3 mu + 3: mu = 3/2 +- i sqrt(3)/2, ratio 1/2
        >>> f.ratio, f.compare(Fraction(1, 2)), f.compare(Fraction(4)), f.compare(Fraction(0))
        (1/2, 0, 1, -1)
        """
        if self.ratio is None:
            raise ValueError("the zero eigenvalue has no term in (17)")
        qs = _sym(q)
        if self.ratio_poly is None:
            diff = qs - self.ratio
            return int(bool(diff > 0)) - int(bool(diff < 0))
        lo, hi = self.ratio_interval
        if qs < lo:
            return -1
        if qs > hi:
            return 1
        # ratio is the only root of ratio_poly in [lo, hi]; q is not a root (irreducible, deg > 1)
        return 1 if self.ratio_poly.count_roots(lo, qs) == 1 else -1


def _ratio_resultant(coeffs: Sequence[int]) -> sp.Poly:
    """``R(t)``: each ``Im(mu)^2 / Re(mu)`` of a nonreal root ``mu`` of ``coeffs`` is a root."""
    x, t = _XR, _T
    re_part, im_part = sp.Integer(0), sp.Integer(0)
    for k, c in enumerate(reversed(coeffs)):
        for j in range(k + 1):
            term = c * sp.binomial(k, j) * x ** (k - j) * (-1) ** (j // 2) * (t * x) ** (j // 2)
            if j % 2 == 0:
                re_part += term
            else:
                im_part += term  # Im(p(x + i y)) / y with y^2 = t x
    res = sp.Poly(sp.resultant(sp.expand(re_part), sp.expand(im_part), x), t)
    if res.is_zero:
        raise ArithmeticError("degenerate resultant")
    return res


def _isolated_roots(coeffs: tuple[int, ...]) -> list[tuple[sp.Expr, mpmath.mpc]]:
    """Every root of an irreducible polynomial: exact (isolated) and evaluated."""
    poly = sp.Poly(list(coeffs), MU)
    if len(coeffs) == 2:
        root = sp.Rational(-coeffs[1], coeffs[0])
        return [(root, mpmath.mpc(_mp(rational(root))))]
    real_boxes, complex_boxes = poly.intervals(all=True)
    boxes = [AlgebraicRoot(coeffs, sp.Rational(a), sp.Rational(b), True)
             for (a, b), _ in real_boxes]
    boxes += [AlgebraicRoot(coeffs, lo, hi, False) for (lo, hi), _ in complex_boxes]
    with mpmath.workdps(WORK_DPS + 10):
        values, error = mpmath.polyroots(list(coeffs), maxsteps=500, extraprec=4 * WORK_DPS,
                                         error=True)
        if error > mpmath.mpf(10) ** (-WORK_DPS):
            raise ArithmeticError("the roots did not converge")
        tiny = mpmath.mpf(10) ** (10 - WORK_DPS)
        on_axis = [mpmath.mpc(v.real, 0) for v in values if abs(mpmath.mpc(v).imag) <= tiny]
        off_axis = [mpmath.mpc(v) for v in values if abs(mpmath.mpc(v).imag) > tiny]
        if len(on_axis) != len(real_boxes):
            raise ArithmeticError("the evaluated real roots do not match the root isolation")
        out = []
        for box in boxes:
            # the complex boxes of sympy touch the real axis: real roots are matched apart
            inside = [v for v in (on_axis if box.real else off_axis) if box.contains(v)]
            if len(inside) != 1:
                raise ArithmeticError("the evaluated roots do not match the isolating boxes")
            out.append((box, inside[0]))
    if len(out) != len(coeffs) - 1:
        raise ArithmeticError("root isolation lost a root")
    return out


@functools.cache
def factor_data(coeffs: tuple[int, ...]) -> FactorData:
    """Roots and exact (17)-ratio of the irreducible integer polynomial ``coeffs``.

    Examples
    --------
    >>> f = factor_data((1, -2))
    >>> f.roots, f.real, f.ratio
    ((2,), (True,), 0)
    >>> factor_data((1, -5, 5)).real, factor_data((1, -5, 7)).ratio
    ((True, True), 3/10)
    """
    isolated = _isolated_roots(coeffs)
    roots = tuple(r for r, _ in isolated)
    values = tuple(v for _, v in isolated)
    real = tuple(bool(r.real) if isinstance(r, AlgebraicRoot) else True for r in roots)
    if coeffs == (1, 0):
        return FactorData(coeffs, roots, real, values, None, None, None, None)
    nonreal = [v for v, r in zip(values, real, strict=True) if not r]
    if not nonreal:
        return FactorData(coeffs, roots, real, values, sp.Integer(0), mpmath.mpf(0), None, None)
    with mpmath.workdps(WORK_DPS + 10):
        if any(v.real <= 0 for v in nonreal):
            raise ArithmeticError("a nonreal Laplacian eigenvalue with Re <= 0")
        t_num = max(v.imag**2 / v.real for v in nonreal)
        centre = sp.Rational(mpmath.nstr(t_num, WORK_DPS, strip_zeros=False))
    lo, hi = centre - _IDENTIFY, centre + _IDENTIFY
    hits = []
    for g, _ in _ratio_resultant(coeffs).factor_list()[1]:
        count = g.count_roots(lo, hi)
        if count:
            hits.append((g, count))
    if len(hits) != 1 or hits[0][1] != 1:
        raise ArithmeticError("the ratio is not isolated: raise the working precision")
    g = hits[0][0]
    if g.degree() == 1:
        c1, c0 = g.all_coeffs()
        ratio = -c0 / c1
        return FactorData(coeffs, roots, real, values, ratio, _mp(rational(ratio)), None, None)
    index = g.count_roots(None, lo)
    ratio = sp.CRootOf(g.as_expr(), index)
    gc = [int(c) for c in g.all_coeffs()]
    with mpmath.workdps(WORK_DPS + 10):
        value = mpmath.findroot(lambda t: mpmath.polyval(gc, t), t_num)
        if not (_mp(rational(lo)) <= value <= _mp(rational(hi))):
            raise ArithmeticError("Newton left the isolating interval")
    return FactorData(coeffs, roots, real, values, ratio, value, g, (lo, hi))


def _primitive(p: sp.Poly) -> tuple[int, ...]:
    _, q = p.clear_denoms()
    q = q.primitive()[1]
    if q.LC() < 0:
        q = -q
    return tuple(int(c) for c in q.all_coeffs())


def _charpoly(M: list[list[Fraction]]) -> sp.Poly:
    return sp.Matrix([[_sym(x) for x in row] for row in M]).charpoly(MU).as_poly(MU)


def _factorise(p: sp.Poly) -> list[tuple[tuple[int, ...], int]]:
    return [(_primitive(f), m) for f, m in sp.Poly(p, MU, domain="QQ").factor_list()[1]]


def factorised_charpoly(M: list[list[Fraction]]) -> list[tuple[tuple[int, ...], int]]:
    """Irreducible factors of ``det(mu I - M)`` (primitive, integer) with multiplicities.

    Examples
    --------
    >>> F = Fraction
    >>> factorised_charpoly([[F(2), F(-1)], [F(0), F(2)]])
    [((1, -2), 2)]
    """
    return sorted(_factorise(_charpoly(M)))


# ------------------------------------------------------------------ spectrum
@dataclass(frozen=True)
class Eigenvalue:
    """One eigenvalue of L (repeated in :attr:`Spectrum.eigenvalues` by multiplicity).

    Attributes
    ----------
    exact : sympy.Rational or AlgebraicRoot
    value : mpmath.mpc
        Evaluated to :data:`WORK_DPS` digits; the imaginary part of a real
        eigenvalue is exactly 0.
    real : bool
    factor : tuple of int
        Its irreducible factor.
    multiplicity : int
        Algebraic multiplicity in L.
    """

    exact: sp.Expr | AlgebraicRoot
    value: mpmath.mpc
    real: bool
    factor: tuple[int, ...]
    multiplicity: int

    @property
    def is_zero(self) -> bool:
        """Whether this is an exact 0."""
        return self.factor == (1, 0)


@dataclass(frozen=True)
class Block:
    """One strongly connected component and its diagonal block of L.

    Attributes
    ----------
    vertices : tuple of int
        1-based, sorted.
    sink : bool
        No edge leaves the component.
    matrix : list of list of Fraction
        ``L`` restricted to the rows and columns of ``vertices``.
    factors : tuple of (tuple of int, int)
        Irreducible factors of its characteristic polynomial with multiplicities.
    """

    vertices: tuple[int, ...]
    sink: bool
    matrix: list[list[Fraction]]
    factors: tuple[tuple[tuple[int, ...], int], ...]

    def jordan(self) -> dict[tuple[int, ...], tuple[int, ...]]:
        """Jordan block sizes (per root) of each factor of the block."""
        return {f: jordan_sizes(self.matrix, f, m) for f, m in self.factors}

    @property
    def charpoly_key(self) -> tuple[tuple[tuple[int, ...], int], ...]:
        """The factorised characteristic polynomial, as a comparable key."""
        return tuple(sorted(self.factors))


@dataclass(frozen=True)
class Spectrum:
    """The exact graph facts and Laplacian spectrum of one graph.

    Attributes
    ----------
    graph : Graph
    laplacian : list of list of Fraction
    blocks : tuple of Block
        The strongly connected components, sorted by smallest vertex.
    sink_sets : tuple of tuple of int
        The vertices of each sink component.
    globally_reachable : tuple of int
        1-based vertices that every vertex has a directed path to.
    factors : tuple of (tuple of int, int)
        Irreducible factors of the characteristic polynomial of L, multiplicities summed.
    eigenvalues : tuple of Eigenvalue
        Each repeated by its multiplicity, sorted by (real, imaginary) part.
    """

    graph: Graph
    laplacian: list[list[Fraction]]
    blocks: tuple[Block, ...]
    sink_sets: tuple[tuple[int, ...], ...]
    globally_reachable: tuple[int, ...]
    factors: tuple[tuple[tuple[int, ...], int], ...]
    eigenvalues: tuple[Eigenvalue, ...]

    @property
    def zero_multiplicity(self) -> int:
        """Algebraic multiplicity of the eigenvalue 0."""
        return dict(self.factors).get((1, 0), 0)

    @property
    def nonzero_factors(self) -> tuple[FactorData, ...]:
        """The factors of the nonzero eigenvalues (the mu of (17))."""
        return tuple(factor_data(f) for f, _ in self.factors if f != (1, 0))

    @property
    def all_real(self) -> bool:
        """Whether every eigenvalue is real (then rhs = 0 and b_max = inf)."""
        return all(e.real for e in self.eigenvalues)

    @property
    def rhs(self) -> sp.Expr:
        """``max Im(mu)^2 / Re(mu)`` over the nonzero eigenvalues, exact (0 if none)."""
        best = self._critical()
        return sp.Integer(0) if best is None else best.ratio

    @property
    def rhs_value(self) -> mpmath.mpf:
        """:attr:`rhs` evaluated to :data:`WORK_DPS` digits."""
        best = self._critical()
        return mpmath.mpf(0) if best is None else best.ratio_value

    def _critical(self) -> FactorData | None:
        factors = [f for f in self.nonzero_factors if f.ratio != 0]
        return max(factors, key=lambda f: f.ratio_value) if factors else None

    def l11_values(self) -> list[mpmath.mpc]:
        """sigma(L11): the eigenvalues of L without one zero, evaluated."""
        values = [e.value for e in self.eigenvalues]
        zero = next(k for k, e in enumerate(self.eigenvalues) if e.is_zero)
        return values[:zero] + values[zero + 1:]

    def l_jordan(self) -> dict[tuple[int, ...], tuple[int, ...]]:
        """Jordan block sizes (per root) of each factor, for L as a whole."""
        return {f: jordan_sizes(self.laplacian, f, m) for f, m in self.factors}


@functools.cache
def spectrum(graph: Graph) -> Spectrum:
    """The exact spectrum and graph facts of ``graph`` (cached).

    Examples
    --------
    >>> s = spectrum(Graph.from_edges([[1, 2], [2, 3], [3, 1]]))
    >>> [mpmath.nstr(e.value, 4) for e in s.eigenvalues], [e.real for e in s.eigenvalues]
    (['(0.0 + 0.0j)', '(1.5 - 0.866j)', '(1.5 + 0.866j)'], [True, False, False])
    >>> s.rhs, s.globally_reachable, s.sink_sets
    (1/2, (1, 2, 3), ((1, 2, 3),))
    """
    n = graph.n
    L = graph.laplacian()
    reach = reachability(graph)
    seen: set[int] = set()
    comps: list[tuple[int, ...]] = []
    for u in range(n):
        if u in seen:
            continue
        comp = tuple(v for v in range(n) if reach[u][v] and reach[v][u])
        seen.update(comp)
        comps.append(comp)
    blocks = []
    for comp in comps:
        members = set(comp)
        sink = not any(i - 1 in members and j - 1 not in members for i, j in graph.edges)
        M = [[L[r][c] for c in comp] for r in comp]
        factors = tuple(_factorise(_charpoly(M)))
        blocks.append(Block(tuple(v + 1 for v in comp), sink, M, factors))
    totals: dict[tuple[int, ...], int] = {}
    for block in blocks:
        for f, m in block.factors:
            totals[f] = totals.get(f, 0) + m
    if sum((len(f) - 1) * m for f, m in totals.items()) != n:
        raise ArithmeticError("the block polynomials do not have degree n")
    eigenvalues = []
    for f, m in totals.items():
        data = factor_data(f)
        for root, is_real, value in zip(data.roots, data.real, data.values, strict=True):
            eigenvalues += [Eigenvalue(root, value, is_real, f, m)] * m
    eigenvalues.sort(key=lambda e: (e.value.real, e.value.imag))
    reachable = tuple(v + 1 for v in range(n) if all(reach[u][v] for u in range(n)))
    sinks = tuple(sorted(b.vertices for b in blocks if b.sink))
    if len(sinks) != totals.get((1, 0), 0):
        raise ArithmeticError("the zero multiplicity is not the number of sink components")
    if bool(reachable) != (len(sinks) == 1) or (reachable and reachable != sinks[0]):
        raise ArithmeticError("globally reachable vertices and sink components disagree")
    return Spectrum(graph, L, tuple(sorted(blocks, key=lambda b: b.vertices)), sinks,
                    reachable, tuple(sorted(totals.items())), tuple(eigenvalues))


def full_charpoly(graph: Graph) -> list[tuple[tuple[int, ...], int]]:
    """The factorised characteristic polynomial of the whole of L (not block by block)."""
    return factorised_charpoly(graph.laplacian())


# ------------------------------------------------------------------ closed loop
def _closed_loop_factor(coeffs: Sequence[int], a: Fraction, b: Fraction) -> list[Fraction]:
    """``Q_p(lambda) = b^d p(-(lambda^2 + a lambda) / b)``, highest degree first."""
    d = len(coeffs) - 1
    base = [Fraction(-1), -a, Fraction(0)]  # -(lambda^2 + a lambda), highest first
    out = [Fraction(0)]
    power = [Fraction(1)]
    for k, c in enumerate(reversed(coeffs)):
        term = [c * b ** (d - k) * x for x in power]
        width = max(len(out), len(term))
        out = [Fraction(0)] * (width - len(out)) + out
        term = [Fraction(0)] * (width - len(term)) + term
        out = [x + y for x, y in zip(out, term, strict=True)]
        power = _polymul(power, base)
    while out and out[0] == 0:
        out.pop(0)
    return out


def _polymul(p: list[Fraction], q: list[Fraction]) -> list[Fraction]:
    out = [Fraction(0)] * (len(p) + len(q) - 1)
    for i, x in enumerate(p):
        for j, y in enumerate(q):
            out[i + j] += x * y
    return out


def _routh(coeffs: list[Fraction]) -> bool | None:
    """Routh test: True if Hurwitz, False if not, None if the table is singular."""
    if coeffs[0] < 0:
        coeffs = [-c for c in coeffs]
    upper, lower = coeffs[0::2], coeffs[1::2]
    first = [upper[0]]
    while lower:
        if lower[0] == 0:
            return None
        first.append(lower[0])
        lower_ext = lower + [Fraction(0)] * (len(upper) - len(lower))
        nxt = [upper[k + 1] - upper[0] * lower_ext[k + 1] / lower[0]
               for k in range(len(upper) - 1)]
        upper, lower = lower, nxt
    return all(c > 0 for c in first)


def _hurwitz_polynomial(coeffs: list[Fraction]) -> bool:
    """Exact: every root of the rational polynomial has a negative real part.

    The Routh table decides; when it is singular (a zero in its first column),
    the roots in the closed right half-plane are counted instead.

    Examples
    --------
    >>> F = Fraction
    >>> _hurwitz_polynomial([F(1), F(3), F(2)]), _hurwitz_polynomial([F(1), F(-1), F(1)])
    (True, False)
    >>> _hurwitz_polynomial([F(1), F(0), F(1)])  # +-i: singular table, counted
    False
    """
    verdict = _routh(coeffs)
    if verdict is not None:
        return verdict
    lam = sp.Symbol("lambda")
    poly = sp.Poly([_sym(c) for c in coeffs], lam, domain="QQ")
    bound = 1 + max(abs(c / coeffs[0]) for c in coeffs[1:])
    B = _sym(Fraction(math.ceil(bound)))
    return poly.count_roots(-sp.I * B, B + sp.I * B) == 0


@dataclass(frozen=True)
class Condition:
    """Condition (17) and the closed loop for one graph and gains, exactly decided.

    Attributes
    ----------
    a, b : Fraction
    lhs : Fraction
        ``a^2 / b``.
    rhs : sympy.Expr
        Exact right-hand side of (17).
    rhs_value : mpmath.mpf
    b_max : mpmath.mpf
        ``a^2 / rhs``, ``inf`` when every nonzero eigenvalue is real.
    a_min : mpmath.mpf
        ``sqrt(b rhs)``.
    sign : int
        The exact sign of ``a^2/b - rhs``.
    holds : bool
        (17), strict.
    hurwitz : bool
        Whether the closed loop (20) is Hurwitz.
    spectral_abscissa : mpmath.mpf
        ``max Re`` over the closed-loop eigenvalues.
    """

    a: Fraction
    b: Fraction
    lhs: Fraction
    rhs: sp.Expr
    rhs_value: mpmath.mpf
    b_max: mpmath.mpf
    a_min: mpmath.mpf
    sign: int
    holds: bool
    hurwitz: bool
    spectral_abscissa: mpmath.mpf


def spectral_abscissa(spec: Spectrum, a: Fraction, b: Fraction) -> mpmath.mpf:
    """``max(-a, max Re(-a/2 +- sqrt(a^2/4 - b mu)))`` over mu in sigma(L11), evaluated."""
    with mpmath.workdps(WORK_DPS):
        am, bm = mpmath.mpf(a.numerator) / a.denominator, mpmath.mpf(b.numerator) / b.denominator
        best = -am
        for mu in spec.l11_values():
            root = mpmath.sqrt(am * am / 4 - bm * mu)
            best = max(best, -am / 2 + abs(root.real))
        return +best


def condition(spec: Spectrum, a: Any, b: Any) -> Condition:
    """Decide (17) and the Hurwitz property exactly for gains ``a``, ``b`` (> 0).

    Examples
    --------
    >>> c = condition(spectrum(Graph.from_edges([[1, 2], [2, 3], [3, 1]])), 2, 1)
    >>> c.rhs, c.holds, c.hurwitz, mpmath.nstr(c.b_max, 5), mpmath.nstr(c.spectral_abscissa, 5)
    (1/2, True, True, '8.0', '-0.5')

    On the boundary ``b = b_max`` (17) fails, exactly:

    >>> c = condition(spectrum(Graph.from_edges([[1, 2], [2, 3], [3, 1]])), 2, 8)
    >>> c.sign, c.holds, c.hurwitz, mpmath.nstr(c.spectral_abscissa, 5)
    (0, False, False, '0.0')
    """
    a, b = rational(a), rational(b)
    if a <= 0 or b <= 0:
        raise ValueError("the gains must be > 0")
    lhs = a * a / b
    sign = min((f.compare(lhs) for f in spec.nonzero_factors if f.ratio != 0), default=1)
    holds = sign > 0
    for f in spec.nonzero_factors:
        by_ratio = f.ratio == 0 or f.compare(lhs) > 0
        by_routh = _hurwitz_polynomial(_closed_loop_factor(f.coeffs, a, b))
        if by_ratio != by_routh:
            raise ArithmeticError(f"(17) by the ratio and by Routh disagree for {f.coeffs}")
    hurwitz = spec.zero_multiplicity == 1 and holds
    abscissa = spectral_abscissa(spec, a, b)
    with mpmath.workdps(WORK_DPS):
        if abs(abscissa) > mpmath.mpf(10) ** (10 - WORK_DPS) and (abscissa < 0) != hurwitz:
            raise ArithmeticError("the abscissa contradicts the exact Hurwitz verdict")
        rhs_value = spec.rhs_value
        am, bm = mpmath.mpf(a.numerator) / a.denominator, mpmath.mpf(b.numerator) / b.denominator
        b_max = mpmath.inf if rhs_value == 0 else am * am / rhs_value
        a_min = mpmath.sqrt(bm * rhs_value)
    return Condition(a, b, lhs, spec.rhs, rhs_value, b_max, a_min, sign, holds, hurwitz,
                     abscissa)


# ------------------------------------------------------------------ reports
@dataclass(frozen=True)
class LinkFailureRow:
    """The graph with one edge removed.

    Attributes
    ----------
    edge : tuple of int
    weight : Fraction
    globally_reachable : bool
    all_real : bool
        Every eigenvalue of the reduced graph is real (rhs = 0, b_max = inf).
    condition : Condition
    """

    edge: tuple[int, int]
    weight: Fraction
    globally_reachable: bool
    all_real: bool
    condition: Condition

    @property
    def stable(self) -> bool:
        """A globally reachable vertex remains and (17) holds."""
        return self.globally_reachable and self.condition.holds


@dataclass(frozen=True)
class Report:
    """The exact main table of one graph and gains.

    Attributes
    ----------
    spectrum : Spectrum
    condition : Condition
    coordinated : bool
        A globally reachable vertex exists and (17) holds.
    """

    spectrum: Spectrum
    condition: Condition

    @property
    def coordinated(self) -> bool:
        """Proposition 2's verdict."""
        return bool(self.spectrum.globally_reachable) and self.condition.holds


def report(graph: Graph, a: Any, b: Any) -> Report:
    """The exact main table for ``graph`` and gains ``a``, ``b``."""
    spec = spectrum(graph)
    return Report(spec, condition(spec, a, b))


def link_failures(graph: Graph, a: Any, b: Any) -> tuple[LinkFailureRow, ...]:
    """One row per edge (sorted order): the graph without it, decided exactly."""
    rows = []
    for k, (edge, weight) in enumerate(zip(graph.edges, graph.weights, strict=True)):
        spec = spectrum(graph.without(k))
        rows.append(LinkFailureRow(edge, weight, bool(spec.globally_reachable), spec.all_real,
                                   condition(spec, a, b)))
    return tuple(rows)


# ------------------------------------------------------------------ classification
def classify(spec: Spectrum) -> frozenset[str]:
    """The catalogue kinds that ``spec`` exhibits, decided exactly.

    ``defective-block``: a strongly connected block of L is not diagonalisable;
    ``jordan-3``: one has a Jordan block of size >= 3; ``defective-sink`` /
    ``defective-nonsink``: such a block is / is not a sink component;
    ``defective-complex``: a nonreal eigenvalue of a block is defective;
    ``defective-irrational``: a real irrational eigenvalue of a block is defective;
    ``coupled-jordan``: L has a Jordan chain through several blocks (its Jordan
    blocks are not the union of the blocks' ones); ``repeated-complex`` /
    ``repeated-real``: a nonreal / a nonzero real eigenvalue of L is repeated;
    ``complex``: L has a nonreal eigenvalue; ``rational-rhs``: the right-hand
    side of (17) is a nonzero rational (so rational gains can sit exactly on
    the boundary); ``identical-components``: two
    strongly connected components of two or more vertices have the same block
    characteristic polynomial; ``several-sinks``: no globally reachable vertex;
    ``weighted-integer``: a weight other than 1, all integers;
    ``weighted-rational``: a weight that is not an integer; ``undirected-part``:
    a component of two or more vertices whose arcs all come in pairs of equal
    weight; ``simple-spectrum``: every nonzero eigenvalue is simple;
    ``large``: more than 8 vehicles.

    Examples
    --------
    >>> sorted(classify(spectrum(Graph.from_edges([[1, 2], [1, 3], [2, 3], [3, 1]]))))
    ['defective-block', 'defective-sink', 'repeated-real']
    """
    kinds: set[str] = set()
    graph = spec.graph
    for block in spec.blocks:
        for f, sizes in block.jordan().items():
            if max(sizes) < 2:
                continue
            kinds.add("defective-block")
            kinds.add("defective-sink" if block.sink else "defective-nonsink")
            if max(sizes) >= 3:
                kinds.add("jordan-3")
            data = factor_data(f)
            if not all(data.real):
                kinds.add("defective-complex")
            if data.degree > 1 and any(data.real):
                kinds.add("defective-irrational")
    union: dict[tuple[int, ...], list[int]] = {}
    for block in spec.blocks:
        for f, sizes in block.jordan().items():
            union.setdefault(f, []).extend(sizes)
    whole = spec.l_jordan()
    if any(sorted(whole[f]) != sorted(union[f]) for f in whole):
        kinds.add("coupled-jordan")
    for f, m in spec.factors:
        if m < 2 or f == (1, 0):
            continue
        kinds.add("repeated-real" if all(factor_data(f).real) else "repeated-complex")
        if any(factor_data(f).real) and not all(factor_data(f).real):
            kinds.add("repeated-real")
    if not spec.all_real:
        kinds.add("complex")
        if spec.rhs.is_Rational:
            kinds.add("rational-rhs")
    if all(m == 1 for f, m in spec.factors if f != (1, 0)):
        kinds.add("simple-spectrum")
    keys = [b.charpoly_key for b in spec.blocks if len(b.vertices) > 1]
    if len(keys) != len(set(keys)):
        kinds.add("identical-components")
    if len(spec.sink_sets) > 1:
        kinds.add("several-sinks")
    if any(w.denominator != 1 for w in graph.weights):
        kinds.add("weighted-rational")
    elif any(w != 1 for w in graph.weights):
        kinds.add("weighted-integer")
    weight = dict(zip(graph.edges, graph.weights, strict=True))
    for block in spec.blocks:
        members = set(block.vertices)
        if len(members) < 2:
            continue
        inner = [(i, j) for i, j in graph.edges if i in members and j in members]
        if all(weight.get((j, i)) == weight[(i, j)] for i, j in inner):
            kinds.add("undirected-part")
    if graph.n > 8:
        kinds.add("large")
    return frozenset(kinds)
