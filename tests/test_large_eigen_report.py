"""The eigen report of fleets whose strongly connected blocks are analysed sparsely."""

from __future__ import annotations

import math

import numpy as np
import pytest

import cpfkit.coordination.analysis as analysis
import cpfkit.graph.spectrum as spectrum_module
from cpfkit.coordination.analysis import eigen_report
from cpfkit.errors import LimitError
from cpfkit.graph.digraph import Digraph
from cpfkit.graph.spectrum import laplacian_spectrum
from cpfkit.limits import LARGE_BLOCK_MIN_VEHICLES
from cpfkit.reports.eigen import eigen_report_dict, format_eigen_report


def _ring(n: int) -> Digraph:
    i = np.arange(1, n + 1)
    return Digraph.from_edges(np.column_stack([i, i % n + 1]), n=n)


def _banded(n: int, seed: int = 0) -> Digraph:
    """A ring with one random chord per vehicle to one of the next 20 (strongly connected)."""
    rng = np.random.default_rng(seed)
    i = np.arange(n)
    chords = np.column_stack([i, (i + rng.integers(2, 20, n)) % n])
    edges = np.unique(np.vstack([np.column_stack([i, (i + 1) % n]), chords]), axis=0)
    return Digraph.from_edges(edges + 1, n=n)


def test_a_large_ring_is_decided_by_its_closed_form():
    n = LARGE_BLOCK_MIN_VEHICLES + 500
    r = eigen_report(_ring(n), 2, 1)
    c = r.condition17
    # independent: mu_k = 1 - exp(2 pi i k / n), ratio 1 + cos(2 pi k / n), largest at k = 1
    theta = 2 * math.pi / n
    assert c.rhs == pytest.approx(1 + math.cos(theta), rel=1e-12)
    assert c.b_max == pytest.approx(4 / (1 + math.cos(theta)), rel=1e-12)
    assert c.certified and c.holds and c.basis == "sparse" and r.coordinated
    # slowest closed-loop mode: the root of lambda^2 + 2 lambda + mu_1 nearest 0
    mu1 = 1 - np.exp(1j * theta)
    slow = max((-2 + np.sqrt(4 - 4 * mu1)) / 2, (-2 - np.sqrt(4 - 4 * mu1)) / 2,
               key=lambda z: z.real)
    assert r.spectral_abscissa == pytest.approx(slow.real, rel=1e-6)
    assert r.laplacian_eigenvalues.size < n  # only the eigenvalues that decide
    data = eigen_report_dict(r)
    assert data["certification"]["methods"] == {"sparse": n}
    text = format_eigen_report(r)
    assert "circulant closed form" in text and f"of {n} in all" in text


def test_the_dense_spectrum_of_a_large_block_is_refused_up_front():
    with pytest.raises(LimitError, match=r"LARGE_BLOCK_MIN_VEHICLES = \d+"):
        laplacian_spectrum(_ring(LARGE_BLOCK_MIN_VEHICLES))


def _sparse_from(monkeypatch, size: int) -> None:
    monkeypatch.setattr(spectrum_module, "LARGE_BLOCK_MIN_VEHICLES", size)
    monkeypatch.setattr(analysis, "LARGE_BLOCK_MIN_VEHICLES", size)


def test_the_ring_by_its_closed_form_agrees_with_the_dense_path(monkeypatch):
    g = _ring(300)  # LAPACK's QR converges slowly on rings: the dense path at 700 takes 40 s
    dense = eigen_report(g, 2, 0.5)
    _sparse_from(monkeypatch, 200)
    sparse = eigen_report(g, 2, 0.5)
    assert sparse.condition17.basis == "sparse" and dense.condition17.basis == "enclosure"
    assert sparse.condition17.rhs == pytest.approx(dense.condition17.rhs, rel=1e-10)
    assert sparse.condition17.b_max == pytest.approx(dense.condition17.b_max, rel=1e-10)
    assert sparse.condition17.certified and dense.condition17.certified
    assert sparse.spectral_abscissa == pytest.approx(dense.spectral_abscissa, rel=1e-8)


@pytest.mark.slow
def test_a_banded_random_fleet_agrees_with_the_dense_path_and_says_what_is_uncertain(
        monkeypatch):
    # unit weights: the Gershgorin discs bound the rhs by 4; the search finds about 1.6, so
    # a^2/b = 2.67 holds for the eigenvalues found, yet is not certain
    g = _banded(300, 1)
    dense = eigen_report(g, 2, 1.5)
    _sparse_from(monkeypatch, 200)
    sparse = eigen_report(g, 2, 1.5)
    c, d = sparse.condition17, dense.condition17
    assert c.basis == "sparse" and d.certified
    assert c.rhs == pytest.approx(d.rhs, rel=1e-8) and c.b_max == pytest.approx(d.b_max, rel=1e-8)
    assert c.holds == d.holds and sparse.hurwitz == dense.hurwitz
    assert sparse.spectral_abscissa == pytest.approx(dense.spectral_abscissa, rel=1e-6)
    assert c.rhs_bounds[0] <= d.rhs * (1 + 1e-9) and d.rhs < c.rhs_bounds[1]
    assert c.rhs < c.lhs < c.rhs_bounds[1] and not c.certified and not sparse.coordinated
    text = format_eigen_report(sparse)
    assert "NOT certified" in text and "heuristic" in text and text.endswith("(exit 1)")
    assert "shift-invert Arnoldi" in text or "Arnoldi" in text
