"""The large sparse block analysis (issue 23) against dense numpy, closed forms and limits.

Every number is checked against an independent computation: ``numpy.linalg.eigvals``
of the dense block (n = 1,000), with (17), b_max and the roots taken by the project's
own functions of :mod:`cpfkit.coordination`.
"""

from __future__ import annotations

import math
import signal
import subprocess
import sys
import textwrap
from dataclasses import fields

import numpy as np
import pytest
import scipy.sparse as sps

import cpfkit.coordination.large_block as lb
from cpfkit.coordination.closed_loop import quadratic_roots
from cpfkit.coordination.condition17 import condition17_from_rhs, im2_over_re
from cpfkit.coordination.large_block import (
    LargeBlockAnalysis,
    circulant_structure,
    large_block_analysis,
    plan_large_block,
    sparse_block_laplacian,
)
from cpfkit.errors import GainsError, GraphError, LimitError
from cpfkit.graph.digraph import Digraph
from cpfkit.graph.spectrum import block_matrix, block_structure

N = 1000
A_GAIN, B_GAIN = 2.0, 1.0


# --------------------------------------------------------------------------- graphs
def ring_edges(n: int) -> np.ndarray:
    """Vehicle i receives from i + 1 (mod n), 1-based."""
    v = np.arange(1, n + 1)
    return np.column_stack([v, np.roll(v, -1)])


def random_scc_edges(n: int, rng: np.random.Generator, chords: int = 2) -> np.ndarray:
    """A ring plus ``chords * n`` distinct random chords: strongly connected, no narrow band."""
    ring = ring_edges(n)
    extra = rng.integers(1, n + 1, size=(3 * chords * n, 2))
    extra = extra[extra[:, 0] != extra[:, 1]]
    keys = np.unique(extra[:, 0] * (n + 1) + extra[:, 1])
    keys = np.setdiff1d(keys, ring[:, 0] * (n + 1) + ring[:, 1])
    keys = rng.permutation(keys)[:chords * n]
    return np.vstack([ring, np.column_stack([keys // (n + 1), keys % (n + 1)])])


def block_of(graph: Digraph, size: int) -> tuple[sps.csr_matrix, bool]:
    """The block of the (only) component with ``size`` vertices, and whether it is a sink."""
    structure = block_structure(graph)
    c = int(np.flatnonzero(structure.sizes() == size)[0])
    return sparse_block_laplacian(graph, structure, c), bool(structure.components.sink[c])


def make_case(name: str) -> tuple[sps.csr_matrix, bool]:
    rng = np.random.default_rng({"ring": 1, "random": 2, "weighted": 3, "nonsink": 4,
                                 "symmetric": 5}[name])
    if name == "ring":
        return block_of(Digraph(N, ring_edges(N), np.ones(N)), N)
    if name == "symmetric":
        half = random_scc_edges(N, rng, chords=1)
        edges = np.unique(np.vstack([half, half[:, ::-1]]), axis=0)
        graph = Digraph(N, edges, np.ones(edges.shape[0]))
        return block_of(graph, N)
    edges = random_scc_edges(N, rng)
    weights = np.ones(edges.shape[0]) if name == "random" else rng.uniform(0.5, 2.0,
                                                                           edges.shape[0])
    if name == "nonsink":  # ten vehicles also listen to a leader outside the block
        listeners = rng.choice(N, size=10, replace=False) + 1
        edges = np.vstack([edges, np.column_stack([listeners, np.full(10, N + 1)])])
        weights = np.concatenate([weights, rng.uniform(0.5, 2.0, 10)])
        return block_of(Digraph(N + 1, edges, weights), N)
    return block_of(Digraph(N, edges, weights), N)


_CASES: dict[str, tuple[sps.csr_matrix, bool]] = {}
_DENSE: dict[str, np.ndarray] = {}
_RESULTS: dict[tuple[str, str, float], LargeBlockAnalysis] = {}


def case(name: str) -> tuple[sps.csr_matrix, bool]:
    if name not in _CASES:
        _CASES[name] = make_case(name)
    return _CASES[name]


def eigvals(L: sps.csr_matrix) -> np.ndarray:
    """numpy's dense eigenvalues, on one BLAS thread (ten times faster on shared cores)."""
    with lb._one_blas_thread():
        return np.linalg.eigvals(L.toarray())


def dense_mu(name: str) -> np.ndarray:
    """The eigenvalues of the dense block, the structural zero of a sink removed."""
    if name not in _DENSE:
        L, sink = case(name)
        mu = eigvals(L)
        if sink:
            mu = np.delete(mu, int(np.argmin(np.abs(mu))))
        _DENSE[name] = mu
    return _DENSE[name]


def dense_reference(name: str, a: float = A_GAIN, b: float = B_GAIN) -> dict[str, float]:
    mu = dense_mu(name)
    rhs = float(np.max(im2_over_re(mu)))
    c = condition17_from_rhs(rhs, a, b)
    l1, l2 = quadratic_roots(mu, a, b)
    abscissa = float(max(l1.real.max(), l2.real.max()))
    return {"rhs": rhs, "b_max": c.b_max, "holds": c.holds, "abscissa": abscissa,
            "hurwitz": abscissa < 0}


def analysed(name: str, method: str, b: float = B_GAIN) -> LargeBlockAnalysis:
    key = (name, method, b)
    if key not in _RESULTS:
        L, sink = case(name)
        _RESULTS[key] = large_block_analysis(L, sink, A_GAIN, b, method=method)
    return _RESULTS[key]


def assert_no_nan(result: LargeBlockAnalysis) -> None:
    for f in fields(result):
        value = getattr(result, f.name)
        if isinstance(value, np.ndarray):
            assert not np.any(np.isnan(value)), f.name
        elif isinstance(value, float | complex):
            assert not np.isnan(value), f.name


# --------------------------------------------------------------------------- the block itself
def test_sparse_block_is_the_dense_block_of_every_component():
    rng = np.random.default_rng(7)
    edges = np.vstack([random_scc_edges(30, rng), ring_edges(20) + 30, [[31, 5], [45, 12]],
                       [[51, 31], [52, 51], [51, 52]]])
    graph = Digraph(52, edges, rng.uniform(0.5, 2.0, edges.shape[0]))
    structure = block_structure(graph)
    assert structure.components.count >= 3
    for c in range(structure.components.count):
        sparse = sparse_block_laplacian(graph, structure, c)
        assert isinstance(sparse, sps.csr_matrix)
        np.testing.assert_array_equal(sparse.toarray(), block_matrix(graph, structure, c))


# --------------------------------------------------------------------------- agreement with dense
GENERAL = [("ring", "shift-invert"), ("random", "shift-invert"), ("random", "krylov"),
           ("weighted", "shift-invert"), ("weighted", "krylov"), ("nonsink", "shift-invert"),
           ("nonsink", "krylov")]


@pytest.mark.parametrize(("name", "method"), GENERAL)
def test_agrees_with_dense_numpy_at_1000(name, method):
    result = analysed(name, method)
    ref = dense_reference(name)
    _, sink = case(name)
    assert result.size == N and result.sink == sink and result.sink == (name != "nonsink")
    assert result.method.startswith("shift-invert" if method == "shift-invert" else "Arnoldi")
    assert result.rhs == pytest.approx(ref["rhs"], rel=1e-8)
    assert result.b_max == pytest.approx(ref["b_max"], rel=1e-8)
    assert result.holds == ref["holds"]
    assert result.hurwitz == ref["hurwitz"]
    assert result.abscissa == pytest.approx(ref["abscissa"], abs=1e-8)
    assert result.agree and result.abscissa_m == pytest.approx(ref["abscissa"], abs=1e-8)
    mu = dense_mu(name)
    critical = result.critical
    assert critical is not None and np.min(np.abs(mu - critical)) < 1e-8
    # every eigenvalue reported is one of the block's (and not the structural zero)
    gaps = np.min(np.abs(result.eigenvalues[:, None] - mu[None, :]), axis=1)
    assert np.max(gaps) < 1e-7 and np.all(result.eigenvalues != 0)
    assert result.residuals.shape == result.eigenvalues.shape
    norm = abs(case(name)[0]).sum(axis=0).max()
    assert result.max_residual <= 1e-8 * norm and result.m_residual <= 1e-8 * norm
    assert result.rhs_upper >= ref["rhs"] and not result.complete
    assert_no_nan(result)


def test_the_verdict_flips_at_b_max_like_the_dense_one():
    ref = dense_reference("weighted")
    for factor, stable in ((0.98, True), (1.02, False)):
        b = ref["b_max"] * factor
        result = analysed("weighted", "shift-invert", b)
        dense = dense_reference("weighted", b=b)
        assert dense["holds"] is stable and dense["hurwitz"] is stable
        assert result.holds is stable and result.hurwitz is stable
        assert result.abscissa == pytest.approx(dense["abscissa"], abs=1e-8)
        assert result.agree
        if not stable:
            assert "fails at the eigenvalue" in result.guarantee and not result.certified


def test_symmetric_block_is_certain_and_real():
    result = analysed("symmetric", "auto")
    ref = dense_reference("symmetric")
    assert result.rhs == 0.0 and result.critical is None and result.b_max == math.inf
    assert result.holds and result.hurwitz and result.certified
    assert np.all(result.eigenvalues.imag == 0)
    assert result.abscissa == pytest.approx(ref["abscissa"], abs=1e-8)
    assert "symmetric" in result.guarantee


def test_gershgorin_bound_certifies_small_b():
    L, sink = case("random")
    upper = analysed("random", "krylov").rhs_upper
    assert math.isfinite(upper)
    result = large_block_analysis(L, sink, A_GAIN, 0.5 * A_GAIN ** 2 / upper, method="krylov")
    assert result.certified and result.holds and result.hurwitz
    assert "for certain" in result.guarantee
    assert not analysed("random", "krylov").certified  # a^2/b = 4 is below the bound


# --------------------------------------------------------------------------- closed forms
def _same_spectrum(closed: np.ndarray, dense: np.ndarray, tol: float) -> None:
    gaps = np.min(np.abs(closed[:, None] - dense[None, :]), axis=1)
    assert np.max(gaps) < tol
    back = np.min(np.abs(dense[:, None] - closed[None, :]), axis=1)
    assert np.max(back) < tol


def test_ring_closed_form_against_dense_and_general():
    L, sink = case("ring")
    circ = circulant_structure(L, sink)
    assert circ is not None and circ.shifts.tolist() == [1] and circ.extra == 0.0
    _same_spectrum(circ.eigenvalue(np.arange(N)), eigvals(L), 1e-9)
    closed = analysed("ring", "auto")
    general = analysed("ring", "shift-invert")
    ref = dense_reference("ring")
    assert closed.method.startswith("circulant") and closed.complete and closed.certified
    theta = 2 * math.pi / N
    assert closed.rhs == pytest.approx(1 + math.cos(theta), rel=1e-14)  # ring: 1 + cos
    general_values = {key: getattr(general, key) for key in ref}
    for other in (general_values, ref):
        assert closed.rhs == pytest.approx(other["rhs"], rel=1e-9)
        assert closed.b_max == pytest.approx(other["b_max"], rel=1e-9)
        assert closed.abscissa == pytest.approx(other["abscissa"], abs=1e-12)
        assert closed.holds == other["holds"] and closed.hurwitz == other["hurwitz"]
    assert closed.max_residual < 1e-12
    assert_no_nan(closed)


def _circulant_block(k: int, shifts: dict[int, float], extra: float,
                     labels: np.ndarray) -> sps.csr_matrix:
    """Arcs labels^-1(m) -> labels^-1(m + s) with weight w_s, and ``extra`` leaving each vertex."""
    order = np.argsort(labels)
    rows, cols, data = [], [], []
    for s, w in shifts.items():
        m = np.arange(k)
        rows.append(order[m])
        cols.append(order[(m + s) % k])
        data.append(np.full(k, -w))
    degree = sum(shifts.values()) + extra
    rows.append(np.arange(k))
    cols.append(np.arange(k))
    data.append(np.full(k, degree))
    return sps.csr_matrix((np.concatenate(data), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(k, k))


@pytest.mark.parametrize("sink", [True, False])
def test_scrambled_weighted_circulant_is_found_and_exact(sink):
    rng = np.random.default_rng(11)
    k = N
    labels = rng.permutation(k)
    L = _circulant_block(k, {1: 1.0, 3: 0.5, 997: 0.25}, 0.0 if sink else 0.125, labels)
    plan = plan_large_block(L, sink)
    assert plan.route == "circulant"
    circ = plan.circulant
    assert circ.weights.size == 3 and circ.extra == (0.0 if sink else 0.125)
    dense = eigvals(L)
    _same_spectrum(circ.eigenvalue(np.arange(k)), dense, 1e-9)
    closed = large_block_analysis(L, sink, A_GAIN, B_GAIN)
    general = large_block_analysis(L, sink, A_GAIN, B_GAIN, method="shift-invert")
    mu = np.delete(dense, int(np.argmin(np.abs(dense)))) if sink else dense
    rhs = float(np.max(im2_over_re(mu)))
    l1, l2 = quadratic_roots(mu, A_GAIN, B_GAIN)
    abscissa = float(max(l1.real.max(), l2.real.max()))
    for result in (closed, general):
        assert result.rhs == pytest.approx(rhs, rel=1e-8)
        assert result.abscissa == pytest.approx(abscissa, abs=1e-9)
        assert result.holds == (A_GAIN ** 2 / B_GAIN > rhs)
    assert closed.complete and not general.complete


def test_non_circulant_blocks_are_not_taken_for_circulant():
    L, sink = case("random")
    assert circulant_structure(L, sink) is None
    ring, _ = case("ring")
    bent = ring.tolil(copy=True)
    bent[5, 6] = -1.5  # one arc heavier: not circulant any more
    bent[5, 5] = 1.5
    assert circulant_structure(bent.tocsr(), True) is None
    assert plan_large_block(bent.tocsr(), True).route == "shift-invert"
    with pytest.raises(GraphError, match="not circulant"):
        plan_large_block(L, sink, "circulant")


# --------------------------------------------------------------------------- limits
def test_a_large_random_block_is_refused_up_front():
    rng = np.random.default_rng(3)
    k = lb.LARGE_BLOCK_KRYLOV_MAX_VEHICLES + 1
    edges = random_scc_edges(k, rng)
    L, sink = block_of(Digraph(k, edges, np.ones(edges.shape[0])), k)
    with pytest.raises(LimitError) as info:
        large_block_analysis(L, sink, A_GAIN, B_GAIN)
    message = str(info.value)
    for needed in (f"block of {k} vehicles refused", "limits.LARGE_BLOCK_LU_MAX_ENTRIES",
                   f"limits.LARGE_BLOCK_KRYLOV_MAX_VEHICLES = {k - 1}", "bandwidth"):
        assert needed in message


def test_limits_are_applied_as_patched(monkeypatch):
    L, sink = case("ring")
    monkeypatch.setattr(lb, "LARGE_BLOCK_MAX_VEHICLES", N - 1)
    with pytest.raises(LimitError, match=r"more than limits.LARGE_BLOCK_MAX_VEHICLES = 999"):
        plan_large_block(L, sink)
    monkeypatch.undo()
    R, rsink = case("random")
    monkeypatch.setattr(lb, "LARGE_BLOCK_LU_MAX_ENTRIES", 1000)
    with pytest.raises(LimitError, match="shift-invert route does not fit"):
        plan_large_block(R, rsink, "shift-invert")
    assert plan_large_block(R, rsink).route == "krylov"
    monkeypatch.setattr(lb, "LARGE_BLOCK_KRYLOV_MAX_VEHICLES", N - 1)
    with pytest.raises(LimitError, match="no sparse route fits"):
        plan_large_block(R, rsink)
    with pytest.raises(LimitError, match="LARGE_BLOCK_KRYLOV_MAX_VEHICLES = 999"):
        plan_large_block(R, rsink, "krylov")


def test_the_plan_states_its_bounds_and_refuses_tiny_blocks():
    L, sink = case("ring")
    plan = plan_large_block(L, sink, "shift-invert")
    assert (plan.route, plan.bandwidth, plan.size, plan.symmetric) == ("shift-invert", 1, N,
                                                                      False)
    assert plan.lu_entries == (N - 1) * 5 and plan.lu_work == N - 1
    tiny = _circulant_block(8, {1: 1.0}, 0.0, np.arange(8))
    assert plan_large_block(tiny, True).route == "circulant"
    with pytest.raises(LimitError, match="at least 11 vehicles"):
        plan_large_block(tiny, True, "krylov")


def test_no_converged_eigenvalue_stops_instead_of_guessing(monkeypatch):
    L, sink = case("ring")  # every eigenvalue of a ring is an extreme point: Arnoldi struggles
    monkeypatch.setattr(lb, "LARGE_BLOCK_ARNOLDI_MAXITER", 1)
    with pytest.raises(LimitError, match="no eigenvalue converged"):
        large_block_analysis(L, sink, A_GAIN, B_GAIN, method="krylov", nev=30)


def test_bad_blocks_and_gains_are_rejected():
    L, sink = case("ring")
    with pytest.raises(GraphError, match=r"scipy\.sparse"):
        large_block_analysis(L.toarray(), sink, A_GAIN, B_GAIN)
    with pytest.raises(GraphError, match="square"):
        large_block_analysis(L[:, :-1], sink, A_GAIN, B_GAIN)
    with pytest.raises(GraphError, match="off-diagonal"):
        large_block_analysis(-L, sink, A_GAIN, B_GAIN)
    with pytest.raises(GraphError, match="sink=False"):
        large_block_analysis(L, False, A_GAIN, B_GAIN)
    N1, nsink = case("nonsink")
    with pytest.raises(GraphError, match="sink=True"):
        large_block_analysis(N1, not nsink, A_GAIN, B_GAIN)
    with pytest.raises(GainsError, match="a must be > 0"):
        large_block_analysis(L, sink, 0.0, B_GAIN)
    with pytest.raises(GainsError, match="b must be finite"):
        large_block_analysis(L, sink, A_GAIN, float("nan"))
    split = sps.block_diag([L, L], format="csr")
    with pytest.raises(GraphError, match="one strongly connected component, got 2"):
        large_block_analysis(split, sink, A_GAIN, B_GAIN)
    with pytest.raises(GraphError, match="method must be one of"):
        large_block_analysis(L, sink, A_GAIN, B_GAIN, method="dense")


# --------------------------------------------------------------------------- SIGTERM
SIGTERM_SCRIPT = textwrap.dedent("""
    import signal
    import sys

    import numpy as np
    import scipy.sparse as sps

    import cpfkit.coordination.large_block as lb
    from cpfkit.cli.main import EXIT_SIGTERM, Terminated


    def stop(signum, frame):
        raise Terminated


    signal.signal(signal.SIGTERM, stop)
    lb.LARGE_BLOCK_KRYLOV_MAX_VEHICLES = 10**6
    k = 40_000
    rng = np.random.default_rng(5)
    tails = np.concatenate([np.arange(k), rng.integers(0, k, 2 * k)])
    heads = np.concatenate([(np.arange(k) + 1) % k, rng.integers(0, k, 2 * k)])
    keep = tails != heads
    A = sps.csr_matrix((np.ones(int(keep.sum())), (tails[keep], heads[keep])), shape=(k, k))
    A.data[:] = 1.0
    L = (sps.diags(np.asarray(A.sum(axis=1)).ravel()) - A).tocsr()
    print("started", flush=True)
    try:
        lb.large_block_analysis(L, True, 2.0, 1.0, method="krylov")
    except Terminated:
        print("terminated", flush=True)
        sys.exit(EXIT_SIGTERM)
    print("finished", flush=True)
""")


def test_sigterm_interrupts_a_long_analysis():
    proc = subprocess.Popen([sys.executable, "-c", SIGTERM_SCRIPT], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "started"
        try:
            proc.wait(timeout=1.0)  # let the eigen-solve start
        except subprocess.TimeoutExpired:
            pass
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 143, err
    assert "terminated" in out and "finished" not in out
