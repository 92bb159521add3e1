"""Graph facts: SCCs and reachability (three algorithms), Lin's lemma, the spectrum, (12)-(14)."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings

from cpfkit.coordination.analysis import matched_deviation
from cpfkit.coordination.decomposition import (
    DENSE_MAX_VEHICLES,
    decomposition,
    exact_decomposition,
    exact_identities,
    identity_residuals,
)
from cpfkit.errors import GraphError
from cpfkit.graph.digraph import Digraph
from cpfkit.graph.reachability import (
    globally_reachable_vertices,
    has_globally_reachable_vertex,
    lin_lemma_check,
    strong_components,
    zero_eigenvalue_multiplicity,
)
from cpfkit.graph.spectrum import dense_block_spectrum, laplacian_spectrum
from tests._strategies import digraphs, float_digraphs, reachable_digraphs, relabelled


def _networkx_globally_reachable(g: Digraph) -> tuple[int, ...]:
    """Second algorithm: networkx attracting components (sinks of the condensation)."""
    sinks = list(nx.attracting_components(g.to_networkx()))
    return tuple(sorted(sinks[0])) if len(sinks) == 1 else ()


def _brute_force_globally_reachable(g: Digraph) -> tuple[int, ...]:
    """Third algorithm: v is globally reachable when every vertex has a path to v."""
    G = g.to_networkx()
    return tuple(v for v in range(1, g.n + 1)
                 if all(nx.has_path(G, u, v) for u in range(1, g.n + 1)))


@pytest.mark.parametrize(("edges", "n", "expected"), [
    ([[1, 2], [2, 3], [3, 1]], 3, (1, 2, 3)),       # the paper's cycle (21)
    ([[2, 1], [3, 1], [4, 2]], 4, (1,)),            # a leader-follower tree, leader 1
    ([[1, 2], [1, 3]], 3, ()),                      # 1 listens to two vehicles that listen to none
    ([[1, 2], [2, 1], [3, 4], [4, 3]], 4, ()),      # two separate pairs
    ([[1, 2], [2, 1], [3, 1]], 3, (1, 2)),
    ([], 1, (1,)),
    ([], 2, ()),
])
def test_globally_reachable_vertices_examples(edges, n, expected):
    g = Digraph.from_edges(edges, n=n)
    assert globally_reachable_vertices(g) == expected
    assert has_globally_reachable_vertex(g) == bool(expected)


@settings(max_examples=100, deadline=None)
@given(digraphs(max_n=8))
def test_scipy_networkx_and_brute_force_agree(g):
    ours = globally_reachable_vertices(g)
    assert ours == _networkx_globally_reachable(g) == _brute_force_globally_reachable(g)
    comps = strong_components(g)
    assert comps.count == nx.number_strongly_connected_components(g.to_networkx())
    assert comps.sink_count == len(list(nx.attracting_components(g.to_networkx())))


@settings(max_examples=80, deadline=None)
@given(digraphs(max_n=7))
def test_lin_lemma_numeric_and_exact(g):
    numeric = lin_lemma_check(g)
    exact = lin_lemma_check(g, exact=True)
    assert numeric.consistent and exact.consistent
    assert numeric.multiplicity == exact.multiplicity == strong_components(g).sink_count
    assert (numeric.multiplicity == 1) == has_globally_reachable_vertex(g)
    coeffs = g.laplacian_exact().charpoly().all_coeffs()  # algebraic multiplicity
    trailing = len(coeffs) - 1 - max(i for i, c in enumerate(coeffs) if c != 0)
    assert trailing == exact.multiplicity


def test_zero_multiplicity_counts_sinks():
    g = Digraph.from_edges([[1, 2], [1, 3], [1, 4]], n=5)
    assert zero_eigenvalue_multiplicity(g) == zero_eigenvalue_multiplicity(g, exact=True) == 4


@settings(max_examples=100, deadline=None)
@given(float_digraphs(max_n=8))
def test_block_spectrum_matches_dense_eigenvalues(g):
    s = laplacian_spectrum(g)
    dense = np.linalg.eigvals(g.laplacian())
    scale = 1.0 + float(np.max(np.abs(dense)))
    assert matched_deviation(s.eigenvalues, dense) <= 1e-6 * scale
    assert np.count_nonzero(s.structural_zero) == strong_components(g).sink_count
    assert np.all(s.eigenvalues[s.structural_zero] == 0)
    assert np.all(s.nonzero.real > 0)  # Lin's lemma: the other eigenvalues are in Re > 0
    assert s.l11_eigenvalues.size == g.n - 1


def test_acyclic_parts_are_exact_out_degrees():
    g = Digraph.from_edges([[2, 1, 0.1], [3, 1, 0.2], [3, 2, 0.7], [4, 3, 3.0]])
    s = laplacian_spectrum(g)
    assert s.eigenvalues.tolist() == [0, 0.1, 0.2 + 0.7, 3.0]


def test_undirected_blocks_have_exactly_real_spectra():
    g = Digraph.from_edges([[1, 2], [2, 1], [2, 3], [3, 2], [3, 1], [1, 3]])
    assert np.all(laplacian_spectrum(g).eigenvalues.imag == 0.0)


@settings(max_examples=60, deadline=None)
@given(relabelled(digraphs(max_n=7)))
def test_spectrum_and_reachability_invariant_under_relabelling(case):
    g, perm = case
    h = g.relabel(perm)
    assert matched_deviation(laplacian_spectrum(g).eigenvalues,
                             laplacian_spectrum(h).eigenvalues) <= 1e-6 * (1 + 2 * g.m * 4)
    assert tuple(sorted(perm[v - 1] for v in globally_reachable_vertices(g))) == \
        globally_reachable_vertices(h)


def test_dense_block_spectrum_counts_split_sinks():
    # a 3-cycle with one arc removed becomes a chain: one sink, eigenvalues 0, 1, 1
    block = np.array([[1.0, -1.0, 0.0], [0.0, 1.0, -1.0], [0.0, 0.0, 0.0]])
    parts, sinks = dense_block_spectrum(block, np.zeros(3, dtype=int))
    values = np.concatenate([p.values for p in parts])
    zero = np.concatenate([p.zero for p in parts])
    assert sinks == 1 and np.count_nonzero(zero) == 1
    assert sorted(values.tolist(), key=abs) == [0.0, 1.0, 1.0]
    assert all(bool(p.real.all()) for p in parts)
    _, sinks_out = dense_block_spectrum(block, np.array([0, 0, 1]))
    assert sinks_out == 0


# --------------------------------------------------------------------------- (12)-(14)
@settings(max_examples=80, deadline=None)
@given(float_digraphs(max_n=8))
def test_identities_14_hold_numerically(g):
    d = decomposition(g)
    scale = 1.0 + float(np.abs(d.L).max())
    assert all(value <= 1e-9 * scale for value in identity_residuals(d).values())
    assert d.beta.sum() == pytest.approx(1.0)
    assert np.all(d.beta >= -1e-12)


@settings(max_examples=50, deadline=None)
@given(digraphs(max_n=6))
def test_identities_14_hold_exactly(g):
    d = exact_decomposition(g)
    checks = exact_identities(d)
    assert all(checks.values()), checks
    beta = d.beta.to_Matrix()
    assert sum(beta) == 1 and all(x >= 0 for x in beta)


@settings(max_examples=50, deadline=None)
@given(reachable_digraphs(max_n=6))
def test_l11_is_nonsingular_with_spectrum_of_L_minus_zero(g):
    d = exact_decomposition(g)
    L11 = d.L11.to_Matrix()
    assert L11.shape == (g.n - 1, g.n - 1)
    assert g.n == 1 or L11.det() != 0
    lam = sp.Symbol("lambda")
    assert sp.expand(g.laplacian_exact().charpoly(lam).as_expr()
                     - lam * L11.charpoly(lam).as_expr()) == 0


def test_exact_identities_detect_a_wrong_decomposition():
    d = exact_decomposition(Digraph.from_edges([[1, 2], [2, 3], [3, 1]]))
    broken = type(d)(d.L, d.F, d.F_inv, d.beta, d.F1, d.F2, d.L11 * sp.QQ(2), d.pivot)
    checks = exact_identities(broken)
    assert not checks["L = F1 L11 F2"] and not checks["F^-1 L F = diag(0, L11)"]
    assert checks["F2 F1 = I"]


def test_decomposition_refuses_huge_dense_matrices():
    g = Digraph(DENSE_MAX_VEHICLES + 1, [], [])
    with pytest.raises(GraphError, match=r"n must be <= 2000, got n = 2001"):
        decomposition(g)
