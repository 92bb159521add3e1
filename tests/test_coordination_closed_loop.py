"""Gains, the closed loop (20), condition (17) and the exact certificate."""

from __future__ import annotations

import itertools
import math
from fractions import Fraction

import control
import numpy as np
import pytest
import sympy as sp
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from cpfkit.coordination.analysis import eigen_report, matched_deviation
from cpfkit.coordination.certificate import (
    EXACT_MAX_VEHICLES,
    ExactCertificate,
    closed_loop_characteristic_polynomial,
    exact_certificate,
    exact_condition17_rhs,
    routh_first_column,
)
from cpfkit.coordination.closed_loop import (
    closed_loop_eigenvalues,
    closed_loop_matrix,
    closed_loop_matrix_symbolic,
    closed_loop_statespace,
    quadratic_roots,
)
from cpfkit.coordination.condition17 import (
    abscissa_sweep,
    condition17,
    condition17_from_rhs,
    condition17_margin,
    derive_root_condition,
    im2_over_re,
    tightness,
)
from cpfkit.coordination.decomposition import decomposition, exact_decomposition
from cpfkit.coordination.gains import CoordinationGains
from cpfkit.coordination.radii import parse_radii, path_radii
from cpfkit.errors import GainsError, ScenarioError
from cpfkit.graph.digraph import Digraph
from tests._strategies import digraphs, gains, reachable_digraphs

CYCLE = Digraph.from_edges([[1, 2], [2, 3], [3, 1]])
MU21 = np.array([1.5 - math.sqrt(3) / 2 * 1j, 1.5 + math.sqrt(3) / 2 * 1j])


# --------------------------------------------------------------------------- gains
def test_gains_keep_exact_values():
    g = CoordinationGains.parse("0.1", "1/3")
    assert g.a_exact == Fraction(1, 10) and g.b_exact == Fraction(1, 3)
    assert g.a == 0.1
    assert CoordinationGains(0.5, 2).a_exact == Fraction(1, 2)


@pytest.mark.parametrize(("a", "b", "message"), [
    (0, 1, r"gains.a must be > 0, got 0"),
    (1, -2.5, r"gains.b must be > 0, got -2.5"),
    (math.inf, 1, r"gains.a must be finite, got inf"),
    (1, math.nan, r"gains.b must be finite, got nan"),
    ("2", 1, r"gains.a must be a finite real number, got '2'"),
    (True, 1, r"gains.a must be a finite real number, got True"),
    (Fraction(1, 10**400), 1, r"gains.a must be > 0 and representable in float64"),
    (Fraction(10**400), 1, r"gains.a must be finite in float64"),
])
def test_bad_gains(a, b, message):
    with pytest.raises(GainsError, match=message):
        CoordinationGains(a, b)


@pytest.mark.parametrize(("a", "b", "message"), [
    ("x", "1", r"gains.a must be a finite real number, got 'x'"),
    ("2", "1/0", r"gains.b must be a finite real number, got '1/0'"),
    ("2", "nan", r"gains.b must be finite, got NaN"),
    ("2", "-1", r"gains.b must be > 0, got -1"),
    ("", "1", r"gains.a must be a finite real number, got ''"),
])
def test_bad_gain_strings(a, b, message):
    with pytest.raises(GainsError, match=message):
        CoordinationGains.parse(a, b)


@pytest.mark.parametrize(("radii", "n", "message"), [
    ([1, 2], 3, r"radii must give one radius per vehicle \(3\), got 2"),
    ([1, 0, 2], 3, r"radii\[2\] must be > 0"),
    ([1, -1, 2], 3, r"radii\[2\] must be > 0"),
    ([1, math.inf, 2], 3, r"radii\[2\] must be finite"),
    ([1, "a", 2], 3, r"radii\[2\] must be a finite real number"),
])
def test_bad_radii(radii, n, message):
    with pytest.raises(ScenarioError, match=message):
        path_radii(radii, n)


def test_parse_radii():
    assert parse_radii("2,3,4", 3) == (2, 3, 4)
    with pytest.raises(ScenarioError, match=r"radii\[2\] must be a finite real number, got 'x'"):
        parse_radii("2,x,4", 3)


# --------------------------------------------------------------------------- roots
@settings(max_examples=100, deadline=None)
@given(st.complex_numbers(max_magnitude=1e3, allow_nan=False, allow_infinity=False), gains())
def test_quadratic_roots_match_numpy_roots(mu, ab):
    a, b = ab
    l1, l2 = quadratic_roots(np.array([mu]), a, b)
    expected = np.roots([1.0, a, b * mu])
    scale = 1.0 + float(np.max(np.abs(expected)))
    assert matched_deviation(np.array([l1[0], l2[0]]), expected) <= 1e-7 * scale
    assert abs(l1[0] * l2[0] - b * mu) <= 1e-9 * (1 + abs(b * mu))


@pytest.mark.parametrize(("mu", "a", "b"), [
    (1.0, 1e200, 1e-200), (1e300, 1e-300, 1e300), (1e-300 + 1e-300j, 1e150, 1e150),
    (0.0, 2.0, 1.0), (1e308 + 1e308j, 1.0, 1.0),
])
def test_quadratic_roots_never_nan(mu, a, b):
    l1, l2 = quadratic_roots(np.array([mu]), a, b)
    assert not np.isnan(l1).any() and not np.isnan(l2).any()
    c = condition17(np.array([mu]) if mu != 0 else np.zeros(0), a, b)
    assert not any(math.isnan(x) for x in (c.lhs, c.rhs, c.b_max, c.a_min))


def test_closed_loop_eigenvalues_of_the_paper_example():
    eig = closed_loop_eigenvalues(MU21, 2.0, 1.0)
    expected = np.array([-2, -1.5 - 0.75**0.5 * 1j, -1.5 + 0.75**0.5 * 1j,
                         -0.5 - 0.75**0.5 * 1j, -0.5 + 0.75**0.5 * 1j])
    assert matched_deviation(eig, expected) < 1e-14


@settings(max_examples=60, deadline=None)
@given(digraphs(max_n=6), gains(),
       st.lists(st.floats(0.2, 5.0), min_size=6, max_size=6),
       st.lists(st.floats(0.2, 5.0), min_size=6, max_size=6))
def test_assembled_closed_loop_has_the_mu_spectrum_for_any_radii(g, ab, r1, r2):
    a, b = ab
    d = decomposition(g)
    A1 = closed_loop_matrix(d, a, b, r1[:g.n])
    A2 = closed_loop_matrix(d, a, b, r2[:g.n])
    assert A1.shape == (2 * g.n - 1, 2 * g.n - 1)
    e1, e2 = np.linalg.eigvals(A1), np.linalg.eigvals(A2)
    mu = closed_loop_eigenvalues(np.linalg.eigvals(d.L11), a, b)
    # Repeated mu give Jordan blocks (a chain of 5 vertices has one of size 4 at mu = 1), whose
    # eigenvalues LAPACK resolves only to ~eps^(1/4). The characteristic polynomial is well
    # conditioned whatever the blocks, so the spectra are compared through its coefficients.
    c1, c2, c_mu = (np.real_if_close(np.poly(e)) for e in (e1, e2, mu))
    tol = 1e-9 * max(1.0, float(np.max(np.abs(c_mu))))
    assert float(np.max(np.abs(c1 - c_mu))) <= tol
    assert float(np.max(np.abs(c1 - c2))) <= tol


def test_symbolic_closed_loop_charpoly_is_free_of_radii():
    A = closed_loop_matrix_symbolic(exact_decomposition(CYCLE))
    lam = sp.Symbol("lambda")
    chi = A.charpoly(lam).as_expr()
    a, b = sp.symbols("a b", positive=True)
    assert {s.name for s in chi.free_symbols} == {"a", "b", "lambda"}
    L11 = exact_decomposition(CYCLE).L11.to_Matrix()
    target = (lam + a) * (lam * (lam + a) * sp.eye(2) + b * L11).det()
    assert sp.expand(chi - target) == 0


def test_statespace_view():
    d = decomposition(CYCLE)
    sys = closed_loop_statespace(d, 2, 1, [2, 3, 4])
    assert isinstance(sys, control.StateSpace)
    assert matched_deviation(sys.poles(), closed_loop_eigenvalues(MU21, 2, 1)) < 1e-9
    assert np.allclose(sys.B[3:], d.F2)


# --------------------------------------------------------------------------- (17)
def test_condition17_of_the_paper_example():
    c = condition17(MU21, 2, 1)
    assert c.lhs == 4 and c.rhs == pytest.approx(0.5, rel=1e-14)
    assert c.holds and c.b_max == pytest.approx(8) and c.a_min == pytest.approx(0.5**0.5)


def test_condition17_edge_cases():
    real = condition17(np.array([1.0, 2.0]), 1, 1)
    assert real.rhs == 0 and math.isinf(real.b_max) and real.a_min == 0 and real.holds
    empty = condition17(np.zeros(0), 1, 1)
    assert empty.rhs == 0 and empty.holds
    bad = condition17(np.array([-1.0 + 0j, 1j]), 1, 1)  # Re(mu) <= 0: no gains help
    assert math.isinf(bad.rhs) and bad.b_max == 0 and math.isinf(bad.a_min) and not bad.holds
    assert im2_over_re(np.array([0.0 + 0j])).tolist() == [math.inf]
    huge = condition17_from_rhs(1e-300, 1e200, 1e-200)
    assert math.isinf(huge.lhs) and math.isinf(huge.b_max) and huge.holds


def test_margin_on_the_eigenvalue_of_eq21_is_exact():
    """L (21) has sigma(L11) = 3/2 +- i sqrt(3)/2 (roots of mu^2 - 3 mu + 3), so Im^2/Re = 1/2."""
    mu = sp.Rational(3, 2) + sp.I * sp.sqrt(3) / 2
    assert sp.expand(mu**2 - 3 * mu + 3) == 0
    re, im = sp.re(mu), sp.im(mu)
    assert condition17_margin(sp.Integer(2), sp.Integer(1), re, im) == sp.Rational(7, 2)
    assert condition17_margin(sp.Integer(1), sp.Integer(2), re, im) == 0


@settings(max_examples=100, deadline=None)
@given(st.floats(0.01, 100), st.floats(-100, 100), gains())
def test_condition17_is_the_root_condition_numerically(re, im, ab):
    a, b = ab
    mu = np.array([complex(re, im)])
    c = condition17(mu, a, b)
    assume(abs(c.lhs - c.rhs) > 1e-6 * max(c.lhs, c.rhs))
    l1, l2 = quadratic_roots(mu, a, b)
    assert c.holds == (max(l1.real[0], l2.real[0]) < 0)


def test_tightness_at_b_max_and_sweep():
    t = tightness(MU21, 2.0, 8.0)
    assert t.tight and t.abscissa_below < 0 < t.abscissa_above
    assert tightness(np.array([1.0]), 2.0, math.inf) is None
    sweep = abscissa_sweep(MU21, 2.0, np.array([1.0, 8.0, 20.0]))
    assert sweep[0] == pytest.approx(-0.5) and abs(sweep[1]) < 1e-12 and sweep[2] > 0
    wrong = tightness(MU21, 2.0, 4.0)  # a wrong b_max is detected
    assert not wrong.tight


def test_symbolic_derivation():
    d = derive_root_condition()
    a, b, mr, mi = (d.symbols[k] for k in ("a", "b", "mu_r", "mu_i"))
    assert sp.expand(d.at_boundary - b * (a**2 * mr - b * mi**2) / 4) == 0
    assert d.crossing_b == [a**2 * mr / mi**2]


# --------------------------------------------------------------------------- (17) vs Hurwitz
@settings(max_examples=80, deadline=None)
@given(reachable_digraphs(max_n=6), gains())
def test_hurwitz_verdict_agrees_with_condition17(g, ab):
    a, b = ab
    r = eigen_report(g, a, b)
    c = r.condition17
    assume(abs(c.lhs - c.rhs) > 1e-6 * max(c.lhs, c.rhs))
    assembled = np.linalg.eigvals(closed_loop_matrix(decomposition(g), a, b))
    assert (float(np.max(assembled.real)) < 0) == c.holds == r.hurwitz == r.coordinated


@settings(max_examples=40, deadline=None)
@given(reachable_digraphs(max_n=5, max_weight=3),
       st.tuples(st.integers(1, 12), st.integers(1, 12)))
def test_exact_certificate_agrees_with_condition17(g, ab):
    a, b = Fraction(ab[0], 2), Fraction(ab[1], 2)
    r = eigen_report(g, a, b, exact=True)
    c = r.condition17
    assume(abs(c.lhs - c.rhs) > 1e-9 * max(c.lhs, c.rhs))
    assert r.exact.hurwitz == c.holds
    assert r.exact.spectrum_identity and r.exact.identities


# --------------------------------------------------------------------------- certificate
@settings(max_examples=100, deadline=None)
@given(st.lists(st.integers(-6, 6), min_size=2, max_size=8))
def test_routh_agrees_with_numpy_roots(tail):
    coeffs = [Fraction(1), *(Fraction(c) for c in tail)]
    column = routh_first_column(coeffs)
    routh_hurwitz = len(column) == len(coeffs) and all(c > 0 for c in column)
    roots = np.roots([float(c) for c in coeffs])
    assume(np.min(np.abs(roots.real)) > 1e-6)
    assert routh_hurwitz == bool(np.all(roots.real < 0))
    if len(column) == len(coeffs) and all(c != 0 for c in column):
        changes = sum((x > 0) != (y > 0) for x, y in itertools.pairwise(column))
        assert changes == int(np.sum(roots.real > 0))


def test_routh_rejects_zero_leading_coefficient():
    with pytest.raises(ValueError, match="leading coefficient"):
        routh_first_column([Fraction(0), Fraction(1)])


def test_certificate_of_the_paper_example_and_its_boundary():
    ok = exact_certificate(CYCLE, CoordinationGains(2, 1))
    assert ok.hurwitz and ok.unstable_roots == 0 and ok.zero_multiplicity == 1
    assert [str(x) for x in ok.characteristic_polynomial] == ["1", "6", "15", "20", "15", "6"]
    boundary = exact_certificate(CYCLE, CoordinationGains(1, 2))  # a^2/b = 1/2 = rhs
    assert boundary.hurwitz is False and boundary.routh_first_column[-1] == 0
    above = exact_certificate(CYCLE, CoordinationGains.parse("1", "2.001"))
    assert above.hurwitz is False and above.unstable_roots == 2
    below = exact_certificate(CYCLE, CoordinationGains.parse("1", "1.999"))
    assert below.hurwitz is True


def test_certificate_without_globally_reachable_vertex():
    g = Digraph.from_edges([[1, 2], [1, 3]])
    c = exact_certificate(g, CoordinationGains(2, 1))
    assert c.hurwitz is False and c.zero_multiplicity == 2


def test_certificate_reaches_n_8_with_float_weights_and_radii():
    rng = np.random.default_rng(8)
    edges = [[i, i % 8 + 1] for i in range(1, 9)] + [[1, 5], [6, 2], [3, 7]]
    g = Digraph(8, edges, rng.uniform(0.3, 2.0, len(edges)))
    c = exact_certificate(g, CoordinationGains(2.5, 0.7), radii=rng.uniform(1, 4, 8))
    r = eigen_report(g, 2.5, 0.7)
    assert c.attempted and c.hurwitz == r.hurwitz
    assert c.identities and c.spectrum_identity


def test_certificate_states_where_it_gives_up():
    big = Digraph.from_edges([[i, i % 70 + 1] for i in range(1, 71)])
    c = exact_certificate(big, CoordinationGains(2, 1))
    assert not c.attempted and c.hurwitz is None
    assert c.reason == f"n = 70 exceeds the exact limit of {EXACT_MAX_VEHICLES} vehicles"
    tight = exact_certificate(CYCLE, CoordinationGains(2, 1), routh_bit_limit=10)
    assert tight.hurwitz is None and "gave up: the Routh array exceeded" in tight.reason
    assert isinstance(tight, ExactCertificate)


def test_exact_rhs_recognises_a_defective_real_eigenvalue():
    # sigma(L) = {0, 3, 3} with a Jordan block: the truth is rhs = 0 and b_max = inf, and the
    # exact certificate says so. LAPACK splits the double eigenvalue by ~sqrt(eps) * 3
    # (3 +- 2.5e-8 j), so the float rhs may only be within (sqrt(eps) 3)^2 / 3 of 0.
    g = Digraph.from_edges([[1, 2], [1, 3], [2, 1], [2, 3], [3, 1, 2]])
    lam = sp.Symbol("lambda")
    assert sp.expand(sp.Matrix(g.laplacian_exact()).charpoly(lam).as_expr()
                     - lam * (lam - 3) ** 2) == 0
    r = eigen_report(g, 1, 1, exact=True)
    assert r.exact.real_spectrum is True and r.exact.rhs == 0.0 and math.isinf(r.exact.b_max)
    assert 0.0 <= r.condition17.rhs <= 3 * np.finfo(float).eps
    assert r.condition17_holds
    real, rhs = exact_condition17_rhs(CYCLE)
    assert not real and rhs == pytest.approx(0.5, rel=1e-15)


def test_exact_rhs_is_skipped_for_large_fleets():
    g = Digraph.from_edges([[i, i % 20 + 1] for i in range(1, 21)])
    c = exact_certificate(g, CoordinationGains(2, 1))
    assert c.rhs is None and "rhs of (17) not refined: n = 20 > 16" in c.reason
    # the Routh verdict still comes: A_cl of the 20-ring is Hurwitz (its mu are simple, so
    # LAPACK's eigenvalues of the assembled matrix are accurate; max Re = -0.0123)
    assembled = np.linalg.eigvals(closed_loop_matrix(decomposition(g), 2, 1))
    assert float(np.max(assembled.real)) < -0.01
    assert c.hurwitz is True


def test_characteristic_polynomial_matches_the_assembled_matrix():
    g = Digraph.from_edges([[1, 2, 2], [2, 3], [3, 1], [3, 2, "1/2"]])
    chi = closed_loop_characteristic_polynomial(g, Fraction(3), Fraction(1, 4))
    A = closed_loop_matrix_symbolic(exact_decomposition(g), 3, sp.Rational(1, 4), [1, 2, 3])
    lam = sp.Symbol("lambda")
    direct = sp.Poly(A.charpoly(lam).as_expr(), lam).all_coeffs()
    assert [sp.Rational(c.numerator, c.denominator) for c in chi] == direct
