"""Claims C1-C4 hold, are registered with their equations, and each can fail (mutation tests)."""

from __future__ import annotations

import functools

import numpy as np
import pytest
import sympy as sp

import cpfkit.coordination.condition17 as eq17
from cpfkit.coordination.analysis import eigen_report
from cpfkit.coordination.closed_loop import _eq20, _NumPy, _SymPy, closed_loop_matrix
from cpfkit.graph.digraph import Digraph
from cpfkit.graph.reachability import strong_components
from cpfkit.symbolic.coordination_law import CoordinationLaw, coordination_input_decentralized
from cpfkit.verification import coordination
from cpfkit.verification.registry import CLAIMS, VerifyContext, run_claims

SMALL = VerifyContext(samples=2000)


@pytest.fixture(scope="module")
def results():
    return {r.id: r for r in run_claims(["C1", "C2", "C3", "C4"])}


def test_claims_are_registered_with_equation_numbers():
    assert {cid: CLAIMS[cid].equation for cid in ("C1", "C2", "C3", "C4")} == {
        "C1": "(16), (18)", "C2": "(13), (20)", "C3": "(17)", "C4": "Lin's lemma"}
    assert CLAIMS["C3"].method == "exact"


@pytest.mark.parametrize("cid", ["C1", "C2", "C3", "C4"])
def test_claim_holds(results, cid):
    assert results[cid].passed, results[cid].detail


# --------------------------------------------------------------------------- mutants
def test_c1_fails_for_a_law_with_R_instead_of_1_over_R():
    def mutant(n, edges, weights, a, b, radii, eta, xi):
        return coordination_input_decentralized(n, edges, weights, a, b,
                                                [1 / r for r in radii], eta, xi)

    outcome = coordination.check_law_forms(decentralized_law=mutant)
    assert not outcome.passed and "(16) != (18)" in outcome.detail


def test_c1_checks_the_per_vehicle_law_that_is_simulated():
    class WrongSign(CoordinationLaw):
        def laplacian_row(self, xi_i, xi_neighbours, ops):
            return sum((xi_j - xi_i for xi_j in xi_neighbours), 0 * xi_i)

    outcome = coordination.check_law_forms(
        decentralized_law=functools.partial(coordination_input_decentralized, law=WrongSign()))
    assert not outcome.passed


def test_c1_fails_for_a_matrix_law_with_C_instead_of_C_inverse():
    def mutant(L, a, b, radii, eta, xi):
        C = sp.diag(*[1 / r for r in radii])
        return -a * sp.Matrix(eta) - b * C * L * sp.Matrix(xi)

    assert not coordination.check_law_forms(matrix_law=mutant).passed


def test_c1_fails_for_a_transposed_laplacian():
    def mutant(L, a, b, radii, eta, xi):
        C = sp.diag(*[1 / r for r in radii])
        return -a * sp.Matrix(eta) - b * C.inv() * L.T * sp.Matrix(xi)

    assert not coordination.check_law_forms(matrix_law=mutant).passed


def _numeric_mutant(d, a, b, radii=None):
    """A_cl with C where C^-1 belongs in (20): its eigenvalues then depend on the radii."""
    R = np.ones(d.L.shape[0]) if radii is None else np.asarray(radii, dtype=float)
    C = np.diag(1 / R)
    return _eq20(a, b, C, C, d.F1, d.F2, d.L11, _NumPy)


def _symbolic_mutant(d, a, b, radii):
    n = d.L.shape[0]
    R = radii or [sp.Symbol(f"R{i}", positive=True) for i in range(1, n + 1)]
    C = sp.diag(*[1 / r for r in R])
    return _eq20(a, -b, C, C.inv(), d.F1.to_Matrix(), d.F2.to_Matrix(), d.L11.to_Matrix(),
                 _SymPy)


def test_c2_fails_when_the_eigenvalues_depend_on_C():
    outcome = coordination.check_closed_loop_spectrum(SMALL, builder=_numeric_mutant)
    assert not outcome.passed and "differs from the mu-roots" in outcome.detail


def test_c2_exact_part_fails_for_a_sign_error():
    outcome = coordination.check_closed_loop_spectrum(SMALL, symbolic_builder=_symbolic_mutant)
    assert not outcome.passed and "charpoly(A_cl) !=" in outcome.detail


def test_c2_passes_with_the_real_builder():
    assert coordination.check_closed_loop_spectrum(SMALL, builder=closed_loop_matrix).passed


MU21 = np.array([1.5 + 0.75**0.5 * 1j, 1.5 - 0.75**0.5 * 1j])  # sigma(L11) of L (21)


@pytest.mark.parametrize(("name", "mutant", "part"), [
    ("root_condition_ratio", lambda r, i: (i / r) * (i / r), "part 1"),   # Re^2 below
    ("root_condition_ratio", lambda r, i: abs(i) / r, "part 1"),          # |Im| for Im^2
    ("root_condition_ratio", lambda r, i: i * i * r, "part 1"),           # Im^2 Re
    ("condition17_gap", lambda a, b, r: a - b * r, "part 1"),             # a for a^2
    ("condition17_gap", lambda a, b, r: b * r - a * a, "part 1"),         # reversed
    ("b_max_of", lambda a, r: a / r, "part 2"),                           # a for a^2
    ("b_max_of", lambda a, r: a * a * r, "part 2"),                       # times ratio
    ("a_min_of", lambda b, r, sqrt=np.sqrt: sqrt(b * r) / 2, "part 3"),
    ("a_min_of", lambda b, r, sqrt=np.sqrt: b * r, "part 3"),             # no root
])
def test_c3_fails_when_a_function_that_decides_17_is_wrong(monkeypatch, name, mutant, part):
    """The registered claim C3 proves the very functions that condition17 and the reports call."""
    monkeypatch.setattr(eq17, name, mutant)
    (outcome,) = run_claims(["C3"])
    assert not outcome.passed and outcome.detail.startswith(part), outcome.detail


def test_a_wrong_ratio_reaches_b_max_the_certificate_and_the_report(monkeypatch):
    """Im^2/Re^2 in place of Im^2/Re moves b_max on eq. (21) from 8 to 12 everywhere."""
    g = Digraph.from_laplacian([list(r) for r in coordination.PAPER_LAPLACIAN])
    assert eq17.condition17(MU21, 2, 1).b_max == pytest.approx(8)
    monkeypatch.setattr(eq17, "root_condition_ratio", lambda r, i: (i / r) * (i / r))
    assert eq17.condition17(MU21, 2, 1).b_max == pytest.approx(12)
    report = eigen_report(g, 2, 1, exact=True)
    assert report.condition17.b_max == pytest.approx(12)
    assert report.exact.b_max == pytest.approx(12)
    assert not coordination.check_root_condition().passed


def test_c4_fails_when_the_graph_direction_is_flipped():
    def reversed_reachable(g: Digraph) -> bool:
        return strong_components(Digraph(g.n, g.edges[:, ::-1].copy(), g.weights)).sink_count == 1

    outcome = coordination.check_lin_lemma(SMALL, reachable=reversed_reachable, exact_subset=20)
    assert not outcome.passed and "globally reachable vertex" in outcome.detail


def test_c4_fails_for_a_test_that_ignores_reachability():
    outcome = coordination.check_lin_lemma(SMALL, reachable=lambda g: True, exact_subset=20)
    assert not outcome.passed


# --------------------------------------------------------------------------- C5
def _rate_mutant(**replaced):
    """The rate module with some functions replaced (a mutant for C5)."""
    import types

    import cpfkit.coordination.rate as rate

    names = ("shifted_coefficients", "rate_gap", "b_interval_of", "b_roots",
             "b_interval_for_rate")
    return types.SimpleNamespace(**{n: replaced.get(n, getattr(rate, n)) for n in names})


def test_c5_holds_and_its_mutants_fail():
    import cpfkit.coordination.rate as rate
    from cpfkit.verification.coordination import check_rate_condition

    assert check_rate_condition().passed

    def half_shift(a, b, alpha, mu_re, mu_im):  # lambda = z - alpha/2: the wrong shift
        return rate.shifted_coefficients(a, b, alpha / 2, mu_re, mu_im)

    def linear_p(a, b, alpha, mu_re, mu_im):  # p Re(q) instead of p^2 Re(q)
        p, q_re, q_im = rate.shifted_coefficients(a, b, alpha, mu_re, mu_im)
        return p * q_re - q_im * q_im

    def wide(l11_mu, a, alpha):  # every b > 0 claimed to meet the target
        return (0.0, float("inf")) if a > 2 * alpha else None

    def upper_only(a, alpha, mu_re, mu_im, sqrt=None):  # forgets the lower root
        lo, hi = rate.b_roots(a, alpha, mu_re, mu_im, sqrt) if sqrt else rate.b_roots(
            a, alpha, mu_re, mu_im)
        return (0 * lo, hi)

    for mutant, part in ((_rate_mutant(shifted_coefficients=half_shift), "part 1"),
                         (_rate_mutant(rate_gap=linear_p), "part 2"),
                         (_rate_mutant(b_roots=upper_only), "part 4"),
                         (_rate_mutant(b_interval_for_rate=wide), "sampled")):
        outcome = check_rate_condition(mutant, samples=2000)
        assert not outcome.passed and outcome.detail.startswith(part), outcome.detail


def test_c5_is_registered_and_holds():
    from cpfkit.verification.registry import run_claims

    (result,) = run_claims(["C5"], jobs=1)
    assert result.passed and result.equation == "(17), (20)"


def test_b_interval_meets_the_target_rate_and_reduces_to_17():
    from cpfkit.coordination.analysis import eigen_report
    from cpfkit.coordination.rate import b_interval_for_rate

    graph = Digraph.from_edges([[1, 2], [2, 3], [3, 1]])  # L (21)
    report = eigen_report(graph, 2, 1, target_rate=0.25)
    lo, hi = report.rate.b_interval
    assert report.guaranteed_rate == pytest.approx(0.5)
    for b, inside in ((lo * 0.98, False), (lo * 1.02, True), (hi * 0.98, True),
                      (hi * 1.02, False)):
        rate = eigen_report(graph, 2, b).guaranteed_rate
        assert (rate > 0.25) is inside, (b, rate)
    # alpha -> 0: the interval is (0, b_max) of (17); mu are the eigenvalues of L11 of (21)
    mu = np.array([1.5 + 0.75 ** 0.5 * 1j, 1.5 - 0.75 ** 0.5 * 1j])
    small = b_interval_for_rate(mu, 2.0, 1e-12)
    assert small[0] < 1e-9 and small[1] == pytest.approx(report.condition17.b_max, rel=1e-9)
    # a target the gains cannot reach is said to be, with its reason
    none = eigen_report(graph, 2, 1, target_rate=1.5).rate
    assert none.b_interval is None and "a > 2 alpha = 3" in none.reason
