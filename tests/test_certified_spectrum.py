"""Certified block eigenvalues (cpfkit.graph.certified) and the (17) decided on them.

References are independent: sympy's Jordan form and exact roots, mpmath's own
polynomial roots and eigenvalues at 60-100 digits.
"""

from __future__ import annotations

from fractions import Fraction

import mpmath
import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

import cpfkit.graph.certified as certified_module
import cpfkit.graph.spectrum as spectrum_module
from cpfkit.cli.main import main
from cpfkit.coordination.analysis import eigen_report
from cpfkit.coordination.condition17 import certified_condition17, condition17_of
from cpfkit.graph.certified import (
    block_eigenvalues_certified,
    clusters,
    isolate_roots,
    ratio_bounds,
)
from cpfkit.graph.digraph import Digraph
from cpfkit.graph.spectrum import laplacian_spectrum

#: A strongly connected 3-vehicle block with a defective double eigenvalue 2 (one Jordan block).
JORDAN3 = [[1, 2], [2, 3], [3, 1], [3, 2]]
#: 4 vehicles: the Jordan block above, and vehicle 4 listening to 1 (a non-sink singleton).
JORDAN4 = [*JORDAN3, [4, 1]]


def _jordan_sizes(edges):
    g = Digraph.from_edges(edges)
    L = g.laplacian_exact()
    _, J = L.jordan_form()
    sizes = {}
    k = 0
    while k < J.rows:
        size = 1
        while k + size < J.rows and J[k + size - 1, k + size] == 1:
            size += 1
        sizes.setdefault(sp.nsimplify(J[k, k]), []).append(size)
        k += size
    return sizes


def test_jordan_chain_is_exactly_real_and_double():
    assert _jordan_sizes(JORDAN3) == {0: [1], 2: [2]}  # the reference: one 2x2 Jordan block
    s = laplacian_spectrum(Digraph.from_edges(JORDAN3))
    assert s.eigenvalues.tolist() == [0, 2, 2]
    assert s.real.all() and s.exact.all() and np.all(s.eigenvalues.imag == 0)
    # LAPACK alone splits it into a complex pair: the reason for the exact path
    lapack = np.linalg.eigvals(Digraph.from_edges(JORDAN3).laplacian())
    assert np.max(np.abs(lapack.imag)) > 1e-10


def test_defective_fleet_verdict_agrees_with_the_exact_certificate():
    # the reported flip: a = 0.001, b = 1e5 on a defective 4-vehicle graph
    g = Digraph.from_edges(JORDAN4)
    r = eigen_report(g, Fraction(1, 1000), Fraction(10**5), exact=True)
    c = r.condition17
    assert c.rhs == 0 and c.b_max == np.inf and c.holds and c.certified and c.basis == "exact"
    assert r.hurwitz and r.coordinated and r.tightness is None
    assert r.exact.hurwitz is True  # the Routh certificate on the whole A_cl agrees
    assert r.spectral_abscissa == pytest.approx(-0.0005, rel=1e-9)


def test_cli_exits_0_on_the_defective_fleet(capsys):
    edges = ",".join(f"{i}:{j}" for i, j in JORDAN4)
    assert main(["eigen", "--edges", edges, "-a", "0.001", "-b", "1e5"]) == 0
    out = capsys.readouterr().out
    line = next(x for x in out.splitlines() if x.strip().startswith("(17) holds"))
    assert line.split("(17) holds")[1].strip() == "yes (proven exactly)"
    assert "inf (every mu is real)" in out and "tight" not in out


@pytest.mark.parametrize(("b", "holds"), [(Fraction(2), False),
                                          (Fraction(2) - Fraction(1, 2**60), True),
                                          (Fraction(2) + Fraction(1, 2**60), False)])
def test_boundary_of_17_is_decided_exactly(b, holds):
    # L (21): rhs = 1/2 exactly, so with a = 1 the boundary is b = 2; floats cannot tell
    # 2 - 2^-60 from 2, the exact decision (Routh on each squarefree factor) can
    s = laplacian_spectrum(Digraph.from_edges([[1, 2], [2, 3], [3, 1]]))
    c = condition17_of(s, Fraction(1), b)
    assert (c.holds, c.certified) == (holds, True)


def test_exact_decision_can_fail_when_the_factors_are_wrong():
    # mutation: hand the decision a factor whose roots violate (17) (mu = 1 +- 2j, ratio 4)
    from cpfkit.graph.certified import Factor

    s = laplacian_spectrum(Digraph.from_edges([[1, 2], [2, 3], [3, 1]]))
    keep = ~s.structural_zero
    bad = Factor((Fraction(1), Fraction(-2), Fraction(5)), 1)
    good = condition17_of(s, Fraction(1), Fraction(2) - Fraction(1, 2**60))
    mutated = certified_condition17(s.eigenvalues[keep], s.radius[keep], s.real[keep],
                                    s.exact[keep], (*s.factors, bad), Fraction(1),
                                    Fraction(2) - Fraction(1, 2**60))
    assert good.holds and not mutated.holds


def test_without_the_exact_path_a_jordan_block_is_not_certified(monkeypatch):
    # the enclosure path never claims what it cannot prove: the cluster stays open
    monkeypatch.setattr(spectrum_module, "EXACT_BLOCK_MAX", 0)
    monkeypatch.setattr(certified_module, "EXACT_BLOCK_MAX", 0)
    g = Digraph.from_edges(JORDAN4)
    r = eigen_report(g, Fraction(1, 10**6), Fraction(10**5))  # a^2/b = 1e-17
    c = r.condition17
    assert r.certification.unresolved == 2
    assert not c.certified and not r.coordinated
    assert c.rhs_bounds[0] == 0.0 < c.lhs < c.rhs_bounds[1]
    assert c.b_max_bounds[1] == np.inf
    # where a^2/b clears every ratio the cluster's disks allow, the enclosure proves (17)
    wide = eigen_report(g, Fraction(1, 1000), Fraction(10**5)).condition17  # a^2/b = 1e-11
    assert wide.rhs_bounds[1] < wide.lhs and wide.certified and wide.holds


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(-9, 9), min_size=3, max_size=9).filter(lambda c: c[0] != 0))
def test_isolation_disks_hold_the_roots(coeffs):
    x = sp.Symbol("x")
    poly = sp.Poly(coeffs, x)
    poly = sp.Poly(sp.quo(poly, sp.gcd(poly, poly.diff(x))), x)  # squarefree part
    poly = sp.Poly(poly.as_expr() / x ** min(k for (k,) in poly.monoms()), x)  # no 0 root
    if poly.degree() < 1:
        return
    c = tuple(Fraction(int(v)) for v in poly.all_coeffs())
    found = isolate_roots(c, 20)
    if found is None or not found[2]:
        return
    with mpmath.workdps(80):
        truth = mpmath.polyroots([int(v) for v in poly.all_coeffs()], maxsteps=400,
                                 extraprec=400)
        centres, radii, _ = found
        for z in truth:  # every true root lies in exactly one disk
            inside = [abs(z - w) <= r for w, r in zip(centres, radii, strict=True)]
            assert sum(inside) == 1
        n_real = sum(1 for w in centres if w.imag == 0)
        assert n_real == len(sp.real_roots(poly))


@settings(max_examples=25, deadline=None)
@given(st.integers(4, 30), st.integers(0, 10**6))
def test_enclosure_disks_hold_the_eigenvalues(k, seed):
    rng = np.random.default_rng(seed)
    A = (rng.random((k, k)) < 3 / k) * rng.integers(1, 4, (k, k)).astype(float)
    np.fill_diagonal(A, 0)
    A[np.arange(k), (np.arange(k) + 1) % k] = 1.0
    block = np.diag(A.sum(axis=1) + 1.0) - A  # a non-sink block (one arc out of each vertex)
    saved = certified_module.EXACT_BLOCK_MAX
    certified_module.EXACT_BLOCK_MAX = 0  # hypothesis runs many examples per test call
    try:
        e = block_eigenvalues_certified(block, sink=False)
    finally:
        certified_module.EXACT_BLOCK_MAX = saved
    assert e.method == "enclosure"
    with mpmath.workdps(40):
        truth = mpmath.eig(mpmath.matrix(block.tolist()), left=False, right=False)
    for z in truth:
        z = complex(z)
        near = np.abs(e.values - z) <= e.radius * (1 + 1e-12)
        assert near.any()


def test_ratio_bounds_contain_the_ratio_over_the_disk():
    rng = np.random.default_rng(5)
    mu = rng.random(50) + 0.1 + 1j * (rng.random(50) - 0.5)
    r = rng.random(50) * 0.05
    lo, hi = ratio_bounds(mu, r, np.zeros(50, dtype=bool))
    theta = np.linspace(0, 2 * np.pi, 64)
    for k in range(50):
        pts = mu[k] + r[k] * np.exp(1j * theta)[:, None] * np.linspace(0, 1, 8)[None, :]
        ratio = pts.imag**2 / pts.real
        assert lo[k] <= ratio.min() + 1e-15 and ratio.max() <= hi[k] + 1e-15


def test_clusters_join_overlapping_disks_only():
    v = np.array([0.0, 1e-9j, 1.0, 1.0 + 3e-8, 5.0])
    assert clusters(v, np.full(5, 1e-8)).tolist() == [0, 0, 1, 2, 3]
    assert clusters(v, np.full(5, 2e-8))[2] == clusters(v, np.full(5, 2e-8))[3]


def test_float_weights_take_the_exact_path_on_their_binary_values():
    g = Digraph.from_edges(JORDAN3, weights=[0.1, 0.1, 0.1, 0.1])
    s = laplacian_spectrum(g)
    assert s.methods == {"exact": 3} and s.real.all()


def test_extreme_weights_stay_finite_and_exact():
    g = Digraph.from_edges(JORDAN3, weights=[1e300, 1e300, 1e300, 1e300])
    s = laplacian_spectrum(g)
    assert np.all(np.isfinite(s.eigenvalues)) and s.real.all() and s.methods == {"exact": 3}
    assert s.eigenvalues[1] == pytest.approx(2e300, rel=1e-15)


def test_empty_rate_interval_is_stated_empty(capsys):
    # L (21), a = 2: -0.5 is the best abscissa, reached at b = 1 only: no b gives rate 0.5
    assert main(["eigen", "--edges", "1:2,2:3,3:1", "-a", "2", "-b", "1",
                 "--target-rate", "0.5"]) == 0
    out = capsys.readouterr().out
    assert "1 < b < 1" not in out
    assert "none: the interval of b is empty" in out
