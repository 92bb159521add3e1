"""An exact Hurwitz certificate for A_cl (eq. 20) with rational L, a, b and R_i.

The certificate does not use floating-point eigenvalues. In exact rational
arithmetic (sympy ``DomainMatrix`` over QQ and :class:`fractions.Fraction`):

1. the characteristic polynomial ``p_L`` of L is computed; ``p_L(mu) = mu p_L11(mu)``
   by (13), which gives ``p_L11``;
2. the characteristic polynomial of ``A_cl`` is formed as
   ``chi(lambda) = (lambda + a) det(lambda (lambda + a) I + b L11)``
   ``= (lambda + a) sum_k (-b)^k c_k s^(m-k)`` with ``s = lambda (lambda + a)``, where
   ``p_L11(mu) = sum_k c_k mu^(m-k)`` (the identity of claim C2);
3. the Routh array of ``chi`` is computed: ``A_cl`` is Hurwitz exactly when every
   entry of its first column is positive (Routh-Hurwitz); a zero or negative
   entry proves that it is not, and with no zero the number of sign changes
   counts the roots in the right half plane.

When the fleet and its rationals are small enough (:data:`DIRECT_MAX_VEHICLES`,
:data:`DIRECT_BIT_LIMIT`) it also
builds the decomposition (12)-(13) exactly, checks the identities (14), and
computes the characteristic polynomial of the assembled ``A_cl`` directly,
which must equal ``chi`` (``spectrum_identity``).

For n <= :data:`SPECTRUM_MAX_VEHICLES` it also settles the right-hand side
of (17) without LAPACK: the squarefree factors of ``p_L11`` have simple roots,
their number of real roots is counted exactly (Sturm sequences, sympy
``count_roots``) and the others are computed to 30 digits (mpmath). A
repeated eigenvalue in a Jordan block, which LAPACK returns as a pair with an
imaginary part of order sqrt(eps), is thereby recognised as real, and
``b_max`` as infinite.

Limits (the certificate says which one stopped it): it is not attempted for
``n >`` :data:`EXACT_MAX_VEHICLES`, and the Routh array gives up once the
digits it has produced exceed :data:`ROUTH_BIT_LIMIT` bits (a deterministic
work measure, about 2 s here). Measured on ring-plus-chord digraphs: small
integer weights are certified up to about n = 48, two-digit decimals up to
about n = 40, float weights (binary fractions with 52-bit denominators) up to
about n = 24; n = 8 takes under 0.1 s.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import sympy as sp
from sympy.polys.matrices import DomainMatrix

import cpfkit.coordination.condition17 as eq17
from cpfkit.coordination.closed_loop import closed_loop_matrix_exact
from cpfkit.coordination.decomposition import exact_decomposition, exact_identities
from cpfkit.coordination.gains import CoordinationGains
from cpfkit.coordination.polynomial import (
    RouthLimitExceeded,
    closed_loop_factor,
    polynomial_product,
    routh_first_column,
)
from cpfkit.coordination.radii import path_radii
from cpfkit.graph.digraph import Digraph
from cpfkit.limits import (
    DIRECT_BIT_LIMIT,
    DIRECT_MAX_VEHICLES,
    EXACT_MAX_VEHICLES,
    ROUTH_BIT_LIMIT,
    SPECTRUM_MAX_VEHICLES,
)

__all__ = [
    "DIRECT_BIT_LIMIT",
    "DIRECT_MAX_VEHICLES",
    "EXACT_MAX_VEHICLES",
    "RHS_DIGITS",
    "ROUTH_BIT_LIMIT",
    "SPECTRUM_MAX_VEHICLES",
    "ExactCertificate",
    "RouthLimitExceeded",
    "closed_loop_characteristic_polynomial",
    "exact_certificate",
    "exact_condition17_rhs",
    "routh_first_column",
]

#: Significant digits of the non-real roots of p_L11 that give the rhs of (17): far more than
#: the 17 of a float, so the float rhs computed from them is correctly rounded.
RHS_DIGITS = 30
#: Iterations sympy's ``nroots`` (mpmath's polyroots) may take to reach RHS_DIGITS; when they
#: do not suffice it raises NoConvergence rather than return fewer digits (its default is 50).
NROOTS_MAX_STEPS = 500

METHOD = ("Routh-Hurwitz on the exact characteristic polynomial "
          "(lambda + a) det(lambda (lambda + a) I + b L11) of A_cl (eq. 20)")


def _fraction(value: Any) -> Fraction:
    return Fraction(int(value.numerator), int(value.denominator))


def closed_loop_characteristic_polynomial(graph: Digraph, a: Fraction,
                                          b: Fraction) -> tuple[Fraction, ...]:
    """``(lambda + a) det(lambda (lambda + a) I + b L11)`` exactly, leading coefficient first.

    Examples
    --------
    >>> closed_loop_characteristic_polynomial(Digraph.from_edges([[1, 2]]), Fraction(2),
    ...                                       Fraction(1))
    (Fraction(1, 1), Fraction(4, 1), Fraction(5, 1), Fraction(2, 1))
    """
    det = closed_loop_factor(_l11_charpoly(graph), a, b)
    return tuple(polynomial_product([Fraction(1), a], det))


def _l11_charpoly(graph: Digraph) -> list[Fraction]:
    L = DomainMatrix.from_Matrix(graph.laplacian_exact()).convert_to(sp.QQ).to_dense()
    p_L = [_fraction(c) for c in L.charpoly()]
    if p_L[-1] != 0:  # pragma: no cover - a Laplacian is singular
        raise ArithmeticError("the Laplacian is not singular")
    return p_L[:-1]  # p_L11(mu) = p_L(mu) / mu, by (13)


def exact_condition17_rhs(graph: Digraph, digits: int = RHS_DIGITS) -> tuple[bool, float]:
    """Whether every eigenvalue of L11 is real (exact), and ``max Im(mu)^2/Re(mu)`` to ``digits``.

    Real roots are counted exactly on each squarefree factor of ``p_L11``;
    the complex ones are computed with mpmath. A complex root with
    ``Re(mu) <= 0`` gives ``inf``.

    Examples
    --------
    >>> exact_condition17_rhs(Digraph.from_edges([[1, 2], [2, 3], [3, 1]]))
    (False, 0.5)
    >>> exact_condition17_rhs(Digraph.from_edges([[2, 1], [3, 2], [3, 1]]))
    (True, 0.0)
    """
    x = sp.Symbol("mu")
    c = _l11_charpoly(graph)
    if len(c) == 1:
        return True, 0.0
    p = sp.Poly([sp.Rational(v.numerator, v.denominator) for v in c], x, domain=sp.QQ)
    all_real, rhs = True, 0.0
    for factor, _ in p.sqf_list()[1]:
        real = factor.count_roots()
        if real == factor.degree():
            continue
        all_real = False
        roots = sorted(factor.nroots(n=digits, maxsteps=NROOTS_MAX_STEPS),
                       key=lambda z: abs(sp.im(z)))
        for z in roots[real:]:
            re, im = sp.re(z), sp.im(z)
            rhs = max(rhs, math.inf if re <= 0 else float(eq17.root_condition_ratio(re, im)))
    return all_real, rhs


@dataclass(frozen=True)
class ExactCertificate:
    """The outcome of the exact certificate.

    Attributes
    ----------
    n, max_vehicles : int
    attempted : bool
        False when ``n > max_vehicles``.
    reason : str
        Why it gave up or skipped a part ("" when everything ran).
    method : str
    zero_multiplicity : int or None
        ``n - rank(L)`` over the rationals.
    characteristic_polynomial : tuple of Fraction or None
        Monic characteristic polynomial of ``A_cl``, leading coefficient first.
    routh_first_column : tuple of Fraction or None
    hurwitz : bool or None
        The exact verdict (None if the Routh array gave up).
    unstable_roots : int or None
        Roots with positive real part, when no zero pivot occurred.
    identities : bool or None
        Whether all identities (13)-(14) hold exactly (direct check).
    spectrum_identity : bool or None
        Whether the characteristic polynomial of the assembled ``A_cl`` equals
        ``characteristic_polynomial`` (direct check).
    real_spectrum : bool or None
        Whether every eigenvalue of L is real (exact; ``n <= SPECTRUM_MAX_VEHICLES``).
    rhs : float or None
        ``max Im(mu)^2/Re(mu)`` of (17) from the 30-digit roots (same condition).
    b_max, a_min : float or None
        The gain limits of (17) from that ``rhs``.
    """

    n: int
    max_vehicles: int
    attempted: bool
    reason: str
    method: str
    zero_multiplicity: int | None = None
    characteristic_polynomial: tuple[Fraction, ...] | None = None
    routh_first_column: tuple[Fraction, ...] | None = None
    hurwitz: bool | None = None
    unstable_roots: int | None = None
    identities: bool | None = None
    spectrum_identity: bool | None = None
    real_spectrum: bool | None = None
    rhs: float | None = None
    b_max: float | None = None
    a_min: float | None = None


def _direct_check(graph: Digraph, gains: CoordinationGains, radii: Sequence[Fraction],
                  chi: Sequence[Fraction]) -> tuple[bool | None, bool | None, str]:
    if graph.n > DIRECT_MAX_VEHICLES:
        return None, None, (f"direct check skipped: n = {graph.n} > {DIRECT_MAX_VEHICLES}")
    d = exact_decomposition(graph)
    A = closed_loop_matrix_exact(d, gains.a_exact, gains.b_exact, radii)
    M = DomainMatrix.from_Matrix(A).convert_to(sp.QQ).to_dense()
    den = 1
    for row in M.to_list():
        for x in row:
            den = math.lcm(den, int(x.denominator))
    cost = M.shape[0] * den.bit_length()
    if cost > DIRECT_BIT_LIMIT:
        return None, None, (f"direct check skipped: (2n - 1) x {den.bit_length()}-bit "
                            f"denominators = {cost} > {DIRECT_BIT_LIMIT}")
    identities = all(exact_identities(d).values())
    direct = tuple(_fraction(c) for c in M.charpoly())
    return identities, direct == tuple(chi), ""


def exact_certificate(graph: Digraph, gains: CoordinationGains,
                      radii: Sequence[Any] | None = None,
                      max_vehicles: int = EXACT_MAX_VEHICLES,
                      routh_bit_limit: float = ROUTH_BIT_LIMIT) -> ExactCertificate:
    """Prove (or refute) exactly that ``A_cl`` is Hurwitz for rational inputs.

    The rational values are ``graph.exact_weight_values()``, ``gains.a_exact``,
    ``gains.b_exact`` and the exact radii (float inputs enter as the binary
    rationals they store).

    Examples
    --------
    >>> g = Digraph.from_edges([[1, 2], [2, 3], [3, 1]])
    >>> c = exact_certificate(g, CoordinationGains(2, 1))
    >>> c.hurwitz, [str(x) for x in c.characteristic_polynomial]
    (True, ['1', '6', '15', '20', '15', '6'])
    >>> exact_certificate(g, CoordinationGains(2, 1), max_vehicles=2).reason
    'n = 3 exceeds the exact limit of 2 vehicles'
    """
    n = graph.n
    if n > max_vehicles:
        return ExactCertificate(n, max_vehicles, False,
                                f"n = {n} exceeds the exact limit of {max_vehicles} vehicles",
                                METHOD)
    R = path_radii(radii, n)
    L = DomainMatrix.from_Matrix(graph.laplacian_exact()).convert_to(sp.QQ)
    multiplicity = n - int(L.rank())
    chi = closed_loop_characteristic_polynomial(graph, gains.a_exact, gains.b_exact)
    reasons = []
    try:
        column: tuple[Fraction, ...] | None = routh_first_column(chi, routh_bit_limit)
    except RouthLimitExceeded as exc:
        column = None
        reasons.append(f"gave up: {exc}")
    hurwitz = unstable = None
    if column is not None:
        complete = len(column) == len(chi) and column[-1] != 0
        hurwitz = complete and all(c > 0 for c in column)
        if complete:
            unstable = sum((x > 0) != (y > 0) for x, y in itertools.pairwise(column))
    identities, same, note = _direct_check(graph, gains, R, chi)
    if note:
        reasons.append(note)
    real = rhs = b_max = a_min = None
    if n <= SPECTRUM_MAX_VEHICLES:
        real, rhs = exact_condition17_rhs(graph)
        limits = eq17.condition17_from_rhs(rhs, gains.a, gains.b)
        b_max, a_min = limits.b_max, limits.a_min
    else:
        reasons.append(f"rhs of (17) not refined: n = {n} > {SPECTRUM_MAX_VEHICLES}")
    return ExactCertificate(n, max_vehicles, True, "; ".join(reasons), METHOD,
                            zero_multiplicity=multiplicity, characteristic_polynomial=chi,
                            routh_first_column=column, hurwitz=hurwitz, unstable_roots=unstable,
                            identities=identities, spectrum_identity=same, real_spectrum=real,
                            rhs=rhs, b_max=b_max, a_min=a_min)
