"""The spectral facts of one large sparse strongly connected block that decide (17) and Hurwitz.

A strongly connected component X of the communication graph contributes the
eigenvalues of its diagonal block ``L_XX`` of ``L = D - A`` (rows and columns
of X, the full weighted out-degree on the diagonal; see
:mod:`cpfkit.graph.spectrum`). A sink block has one structural eigenvalue 0,
which is not an eigenvalue of ``L11``; its other eigenvalues, and every
eigenvalue of a non-sink block, have positive real part. For each remaining
``mu`` the closed loop (20) has the two roots of ``lambda^2 + a lambda + b mu``,
so the block is Hurwitz exactly when (17), ``a^2 / b > Im(mu)^2 / Re(mu)``,
holds for all of them. This module finds the eigenvalues that decide both,
for blocks of thousands to ``10^5`` vehicles, without any dense ``k x k`` matrix.

Routes, chosen by :func:`plan_large_block` before any eigen-solve:

* ``"circulant"`` - the block is a directed ring or, more generally, circulant
  in some labelling (every arc ``i -> i + s mod k`` with a weight ``w_s`` per
  shift ``s``, and the same out-degree at every vertex). All k eigenvalues are
  known in closed form, ``mu_j = e + sum_s w_s (1 - exp(2 pi i j s / k))``,
  evaluated as ``Re = e + sum 2 w_s sin^2(pi j s / k)`` and
  ``Im = -sum w_s sin(2 pi j s / k)``, which keeps full relative accuracy for the
  eigenvalues near 0 that decide (17) on large rings.
* ``"shift-invert"`` - the block, with the structural zero of a sink block
  removed (below), has a narrow band after reverse Cuthill-McKee, so sparse LU
  factors of ``L11 - z I`` fit. ARPACK runs on ``(L11 - z I)^-1`` at ``z = 0``
  to full accuracy (the eigenvalues nearest 0, which cluster there on large
  rings); at points of the parabola ``Re z = Im(z)^2 / t`` of the best ratio
  ``t`` found so far and at support points of the numerical range of ``L_XX``
  (its boundary is the convex hull of the spectrum for a normal block, and the
  critical eigenvalue is a vertex of that hull); and around the current
  critical eigenvalue (a local search of the left boundary of the spectrum,
  where (17) is decided). A scanning shift is first aimed: a short run to a
  loose tolerance finds the spectrum near it, and the accurate run is made at
  the rough eigenvalue of largest ratio, where ARPACK converges fast even in a
  dense part of the spectrum. Independently it runs on ``(M - sigma I)^-1`` for
  ``M = [[0, I], [-b L11, -a I]]`` at ``sigma = 0``, just right of the predicted
  rightmost eigenvalue and at aimed shifts on the imaginary axis; one solve with
  ``M - sigma I`` is one solve with ``L11 + sigma (a + sigma) / b I``.
* ``"krylov"`` - no factorization fits (random graphs have no narrow band):
  ARPACK with matrix-vector products only, for the smallest real parts, the
  largest imaginary parts, the extreme points of the spectrum in directions
  between (rotations ``exp(-i phi) L11``, refined along the normal of the
  critical parabola) and the rightmost eigenvalues of ``M``.

The structural zero of a sink block is removed exactly: with a pivot vertex p
and the others q, ``T = [1, e_q]`` gives ``T^-1 L T = [[0, r], [0, L11]]``,
``r = L[p, q]`` and ``L11 = L[q, q] - 1 r``, whose eigenvalues are those of L but
one 0. ``L11`` is applied as a sparse matrix and a rank-one term; solves use the
LU factors of the grounded block ``L[q, q] - z I`` (a nonsingular M-matrix at
``z = 0``) and the Sherman-Morrison formula. Every eigenvector of ``L11`` is
lifted to one of ``L_XX`` and its residual ``||L_XX x - mu x|| / ||x||`` is
computed with the block itself.

What is guaranteed: every eigenvalue reported is an exact eigenvalue of
``L_XX + E`` with ``||E||_2`` at most its residual, so the ``rhs`` over them is,
up to that backward error, a lower bound on the true right-hand side of (17)
and ``b_max`` an upper bound. The Gershgorin discs of the rows and of the
columns give a rigorous upper bound ``rhs_upper`` (a disc of centre c and
radius r <= c holds ratios up to ``2 r^2 / (c + sqrt(c^2 - r^2))``); when
``a^2 / b > rhs_upper`` the verdict is certain. Between the two, that no
eigenvalue was missed is not guaranteed by the sparse routes: the search is a
heuristic, and :class:`LargeBlockAnalysis` says which. A symmetric block has a
real positive spectrum (certain verdict), and a circulant one is exact.

The limits (sizes, LU entries and work) are in :mod:`cpfkit.limits`; a block
beyond all of them is refused up front with :class:`~cpfkit.errors.LimitError`.

Use for the whole spectrum (with :mod:`cpfkit.graph.spectrum`): the blocks of a
:class:`~cpfkit.graph.spectrum.BlockStructure` of at least
:data:`~cpfkit.limits.LARGE_BLOCK_MIN_VEHICLES` vehicles go through
``large_block_analysis(sparse_block_laplacian(graph, structure, c),
structure.components.sink[c], a, b)``, the others through the dense block
eigenvalues; the fleet's ``rhs`` is the largest over the blocks, ``b_max = a^2 / rhs``,
and ``A_cl`` is Hurwitz when every block is (its eigenvalue ``-a`` always is), given
a globally reachable vertex (one sink block). ``plan_large_block`` says beforehand
which route a block takes, or raises the refusal, without any eigen-solve.
ARPACK calls back into Python at every step, so signal handlers (SIGINT,
SIGTERM) interrupt a long analysis promptly.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import glob
import math
import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sps
from scipy.sparse.csgraph import connected_components, reverse_cuthill_mckee
from scipy.sparse.linalg import ArpackNoConvergence, LinearOperator, eigs, eigsh, splu

from cpfkit._arrays import readonly
from cpfkit._validate import positive_finite
from cpfkit.coordination.closed_loop import quadratic_roots
from cpfkit.coordination.condition17 import condition17_from_rhs, im2_over_re
from cpfkit.errors import GainsError, GraphError, LimitError
from cpfkit.graph.digraph import Digraph
from cpfkit.graph.spectrum import BlockStructure
from cpfkit.limits import (
    LARGE_BLOCK_ARNOLDI_MAXITER,
    LARGE_BLOCK_KRYLOV_MAX_VEHICLES,
    LARGE_BLOCK_LU_MAX_ENTRIES,
    LARGE_BLOCK_LU_MAX_WORK,
    LARGE_BLOCK_MAX_VEHICLES,
    LARGE_BLOCK_MIN_VEHICLES,
)

__all__ = [
    "LARGE_BLOCK_ARNOLDI_MAXITER",
    "LARGE_BLOCK_KRYLOV_MAX_VEHICLES",
    "LARGE_BLOCK_LU_MAX_ENTRIES",
    "LARGE_BLOCK_LU_MAX_WORK",
    "LARGE_BLOCK_MAX_VEHICLES",
    "LARGE_BLOCK_MIN_VEHICLES",
    "METHODS",
    "Circulant",
    "LargeBlockAnalysis",
    "LargeBlockPlan",
    "circulant_structure",
    "large_block_analysis",
    "plan_large_block",
    "sparse_block_laplacian",
]

#: The routes of :func:`large_block_analysis` (``"auto"`` picks the first that fits).
METHODS = ("auto", "circulant", "shift-invert", "krylov")
#: Smallest block (after removing the structural zero) the sparse routes handle: ARPACK
#: needs a few more dimensions than the eigenvalues it is asked for.
_SMALLEST = 10
#: Eigenpairs whose residual exceeds this times ``||L_XX||_1`` are discarded (not converged).
_RESIDUAL_RTOL = 1e-8
#: Two eigenvalues closer than this times ``||L_XX||_1`` are one (found by two searches).
_SAME_RTOL = 1e-9
#: ``abscissa_l`` and ``abscissa_m`` agree within this times ``max(1, a, sqrt(b ||L||_1))``.
_AGREE_RTOL = 1e-6
#: Relative safety factor on the Gershgorin bound (its sums are rounded).
_GERSHGORIN_SLACK = 1e-9
#: Closed-loop eigenvalues kept in ``rightmost``; eigenvalues of each kind kept from a closed form.
_SHOWN = 8
#: Restarts of an ARPACK run at a scanning shift (not 0): far from a dense part of the
#: spectrum many eigenvalues are about as near as the wanted ones and the run would not
#: converge in any useful time; its converged pairs are used.
_SCAN_MAXITER = 10
#: Tolerance and restarts of the short run that aims a scanning shift at the spectrum near
#: it: when the spectrum near the shift is dense and far, even the loose run does not
#: converge, and more restarts would not help either.
_AIM_TOL = 1e-3
_AIM_MAXITER = 4
#: Weight values tried as the generator of a circulant labelling.
_GENERATORS_TRIED = 4


# --------------------------------------------------------------------------- the block
def sparse_block_laplacian(graph: Digraph, structure: BlockStructure,
                           component: int) -> sps.csr_matrix:
    """The diagonal block ``L_XX`` of component X as a sparse matrix.

    The same matrix as :func:`cpfkit.graph.spectrum.block_matrix`: rows and
    columns of the component's vertices in the order of
    ``structure.members(component)``, the full weighted out-degree on the
    diagonal (arcs leaving X included), ``-w`` for each arc inside X.

    Parameters
    ----------
    graph : Digraph
    structure : BlockStructure
        From :func:`cpfkit.graph.spectrum.block_structure`.
    component : int
        Index of the strongly connected component.

    Returns
    -------
    scipy.sparse.csr_matrix, shape (k, k)

    Examples
    --------
    >>> from cpfkit.graph.spectrum import block_structure
    >>> g = Digraph.from_edges([[1, 2], [2, 3], [3, 1], [3, 4]])
    >>> s = block_structure(g)
    >>> c = int(s.components.labels[0])
    >>> sparse_block_laplacian(g, s, c).toarray().tolist()
    [[1.0, -1.0, 0.0], [0.0, 1.0, -1.0], [-1.0, 0.0, 2.0]]
    """
    members = structure.members(component)
    k = members.size
    arcs = structure.edges_of(component)
    rows = structure.position[graph.edges[arcs, 0] - 1]
    cols = structure.position[graph.edges[arcs, 1] - 1]
    diagonal = np.arange(k)
    data = np.concatenate([structure.degree[members], -graph.weights[arcs]])
    return sps.csr_matrix((data, (np.concatenate([diagonal, rows]),
                                  np.concatenate([diagonal, cols]))), shape=(k, k))


def _checked_block(L_block: Any, sink: bool) -> sps.csr_matrix:
    """``L_block`` as a float csr matrix, or GraphError unless it is a block of a Laplacian."""
    if not sps.issparse(L_block):
        raise GraphError(f"L_block must be a scipy.sparse matrix, got {type(L_block).__name__}")
    if L_block.ndim != 2 or L_block.shape[0] != L_block.shape[1] or L_block.shape[0] < 2:
        raise GraphError(f"L_block must be square with at least 2 rows, got shape "
                         f"{L_block.shape}")
    if np.iscomplexobj(L_block.data):
        raise GraphError("L_block must be real, got a complex matrix")
    L = sps.csr_matrix(L_block, dtype=np.float64, copy=True)
    L.sum_duplicates()
    L.eliminate_zeros()
    if not np.all(np.isfinite(L.data)):
        raise GraphError("L_block must be finite, got inf or NaN entries")
    coo = L.tocoo()
    off = coo.row != coo.col
    if np.any(coo.data[off] > 0):
        i = int(np.flatnonzero(off & (coo.data > 0))[0])
        raise GraphError(f"L_block off-diagonal entries must be <= 0 (L = D - A), got "
                         f"{coo.data[i]} at ({coo.row[i]}, {coo.col[i]})")
    diagonal = L.diagonal()
    radius = -np.bincount(coo.row[off], weights=coo.data[off], minlength=L.shape[0])
    slack = diagonal - radius
    tol = 64 * np.finfo(float).eps * np.maximum(diagonal, radius)
    if np.any(slack < -tol):
        i = int(np.argmin(slack))
        raise GraphError(f"L_block row {i} sums to {slack[i]:.3g} < 0: the diagonal must be "
                         "the full out-degree")
    if sink and np.any(slack > tol):
        i = int(np.argmax(slack))
        raise GraphError(f"L_block row {i} sums to {slack[i]:.3g} != 0 but sink=True "
                         "(no arc leaves a sink block)")
    if not sink and not np.any(slack > tol):
        raise GraphError("every row of L_block sums to 0 but sink=False (a non-sink block "
                         "has an arc leaving it)")
    count = connected_components(sps.csr_matrix((np.ones(int(off.sum())),
                                                 (coo.row[off], coo.col[off])), shape=L.shape),
                                 directed=True, connection="strong")[0]
    if count != 1:
        raise GraphError(f"L_block must be the block of one strongly connected component, got "
                         f"{count} components")
    return L


# --------------------------------------------------------------------------- circulant blocks
@dataclass(frozen=True)
class Circulant:
    """A circulant labelling of a block: arc ``order[m] -> order[(m + s) mod k]`` has weight w_s.

    Attributes
    ----------
    order : numpy.ndarray of int, shape (k,)
        ``order[m]`` is the block index of the vertex labelled m.
    shifts : numpy.ndarray of int
        The shifts s, ascending.
    weights : numpy.ndarray of float
        ``weights[i]`` is the weight of every arc of shift ``shifts[i]``.
    extra : float
        The weight of the arcs leaving the block, the same at every vertex
        (0 for a sink block).
    """

    order: np.ndarray
    shifts: np.ndarray
    weights: np.ndarray
    extra: float

    @property
    def size(self) -> int:
        """Number of vertices k."""
        return int(self.order.size)

    def eigenvalue(self, j: np.ndarray) -> np.ndarray:
        """``mu_j`` for the indices ``j`` (closed form, accurate near 0).

        Examples
        --------
        >>> ring = Circulant(np.arange(4), np.array([1]), np.array([1.0]), 0.0)
        >>> ring.eigenvalue(np.arange(4)).round(12).tolist()
        [0j, (1-1j), (2+0j), (1+1j)]
        """
        j = np.asarray(j, dtype=np.int64)
        k = self.size
        re = np.full(j.shape, float(self.extra))
        im = np.zeros(j.shape)
        for s, w in zip(self.shifts.tolist(), self.weights.tolist(), strict=True):
            m = (j * s) % k
            m = np.where(2 * m > k, m - k, m)  # the angle in (-pi, pi]: sin keeps its accuracy
            re += 2.0 * w * np.sin(np.pi * m / k) ** 2
            im -= np.where(2 * m == k, 0.0, w * np.sin(2.0 * np.pi * m / k))  # sin(pi) = 0
        return re + 1j * im

    def eigenvector(self, j: int) -> np.ndarray:
        """The Fourier eigenvector of ``mu_j`` in block order (unit entries)."""
        k = self.size
        labels = np.empty(k, dtype=np.int64)
        labels[self.order] = np.arange(k)
        return np.exp(2j * np.pi * ((int(j) * labels) % k) / k)


def _circulant_check(tails: np.ndarray, heads: np.ndarray, w: np.ndarray,
                     labels: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray] | None:
    """The shifts and weights if every arc's shift under ``labels`` has one weight, k arcs."""
    delta = (labels[heads] - labels[tails]) % k
    shifts, inverse, counts = np.unique(delta, return_inverse=True, return_counts=True)
    if np.any(counts != k) or np.any(shifts == 0):
        return None
    low = np.full(shifts.size, np.inf)
    high = np.full(shifts.size, -np.inf)
    np.minimum.at(low, inverse, w)
    np.maximum.at(high, inverse, w)
    if np.any(low != high):
        return None
    return shifts, low


def circulant_structure(L_block: Any, sink: bool | None = None) -> Circulant | None:
    """A circulant labelling of the block, or None when none is found.

    Two labellings are tried: the block's own order, and the order along the
    arcs of one weight that occurs once per vertex (a generator of the cyclic
    group when it forms one k-cycle). A labelling is accepted only after every
    arc is checked: each shift ``s`` occurs at every vertex, all its arcs have
    the same weight, and the weight leaving the block is the same at every
    vertex. A circulant block not found this way (equal weights in a
    scrambled labelling) is left to the general routes, which are correct
    but slower.

    Parameters
    ----------
    L_block : scipy.sparse matrix, shape (k, k)
    sink : bool, optional
        Whether the block is a sink (checked by :func:`large_block_analysis`).

    Returns
    -------
    Circulant or None

    Examples
    --------
    >>> import scipy.sparse as sps
    >>> L = sps.csr_matrix(np.array([[1.0, -1, 0], [0, 1, -1], [-1, 0, 1]]))
    >>> c = circulant_structure(L)
    >>> c.shifts.tolist(), c.weights.tolist(), c.extra
    ([1], [1.0], 0.0)
    """
    L = sps.csr_matrix(L_block, dtype=np.float64)
    k = L.shape[0]
    coo = L.tocoo()
    off = (coo.row != coo.col) & (coo.data != 0)
    tails, heads, w = coo.row[off], coo.col[off], -coo.data[off]
    if tails.size == 0 or np.any(w <= 0):
        return None
    per_vertex = np.bincount(tails, minlength=k)
    if np.any(per_vertex != per_vertex[0]):
        return None
    inside = np.bincount(tails, weights=w, minlength=k)
    leaving = L.diagonal() - inside
    scale = float(np.max(np.abs(L.diagonal())))
    if sink:
        extra = 0.0
        if np.any(np.abs(leaving) > 64 * np.finfo(float).eps * scale):
            return None
    else:
        extra = float(np.median(leaving))
        if np.any(np.abs(leaving - extra) > 64 * np.finfo(float).eps * scale):
            return None
        extra = max(extra, 0.0)
    hypotheses: list[np.ndarray] = [np.arange(k)]
    first = np.sort(w[tails == 0])
    values, counts = np.unique(first, return_counts=True)
    for value in values[counts == 1][:_GENERATORS_TRIED].tolist():
        mine = w == value
        if np.count_nonzero(mine) != k or np.any(np.bincount(tails[mine], minlength=k) != 1):
            continue
        successor = np.empty(k, dtype=np.int64)
        successor[tails[mine]] = heads[mine]
        labels = np.full(k, -1, dtype=np.int64)
        v = 0
        for m in range(k):
            if labels[v] >= 0:
                break
            labels[v] = m
            v = int(successor[v])
        if np.all(labels >= 0):
            hypotheses.append(labels)
    for labels in hypotheses:
        found = _circulant_check(tails, heads, w, labels, k)
        if found is not None:
            order = np.empty(k, dtype=np.int64)
            order[labels] = np.arange(k)
            return Circulant(readonly(order, copy=False), readonly(found[0], np.int64),
                             readonly(found[1]), float(extra))
    return None


# --------------------------------------------------------------------------- planning
@dataclass(frozen=True)
class LargeBlockPlan:
    """How :func:`large_block_analysis` treats a block, decided before any eigen-solve.

    Attributes
    ----------
    size : int
        Number of vertices k of the block.
    sink : bool
    route : str
        ``"circulant"``, ``"shift-invert"`` or ``"krylov"``.
    symmetric : bool
        Whether ``L_XX`` is symmetric (real spectrum).
    bandwidth : int
        Bandwidth of the (grounded) block after reverse Cuthill-McKee.
    lu_entries : float
        Upper bound ``n (3 bandwidth + 2)`` on the entries of one LU factorization.
    lu_work : float
        ``n bandwidth^2``: the work of one banded factorization, up to a constant.
    circulant : Circulant or None
    reason : str
        Why this route, in one sentence with the limits that decided it.
    """

    size: int
    sink: bool
    route: str
    symmetric: bool
    bandwidth: int
    lu_entries: float
    lu_work: float
    circulant: Circulant | None
    reason: str


def _grounded(L: sps.csr_matrix, sink: bool) -> tuple[int | None, np.ndarray]:
    """The pivot removed from a sink block (fewest arcs) and the remaining indices."""
    k = L.shape[0]
    if not sink:
        return None, np.arange(k)
    p = int(np.argmin(np.diff(L.indptr)))
    return p, np.delete(np.arange(k), p)


def _rcm(B: sps.csr_matrix) -> tuple[np.ndarray, int]:
    """Reverse Cuthill-McKee order of the symmetrised pattern of B and its bandwidth."""
    pattern = abs(B) + abs(B).T
    perm = reverse_cuthill_mckee(sps.csr_matrix(pattern), symmetric_mode=True)
    perm = np.asarray(perm, dtype=np.int64)
    inverse = np.empty_like(perm)
    inverse[perm] = np.arange(perm.size)
    coo = B.tocoo()
    band = int(np.max(np.abs(inverse[coo.row] - inverse[coo.col]))) if coo.nnz else 0
    return perm, band


def _refuse(k: int, why: str) -> LimitError:
    return LimitError(f"block of {k} vehicles refused: {why}")


def plan_large_block(L_block: Any, sink: bool, method: str = "auto") -> LargeBlockPlan:
    """Choose the route of :func:`large_block_analysis`, or refuse the block up front.

    Rules, in order (``method="auto"``): a circulant block is exact at any size
    up to ``LARGE_BLOCK_MAX_VEHICLES``; a block whose banded LU bound after
    reverse Cuthill-McKee is within ``LARGE_BLOCK_LU_MAX_ENTRIES`` entries and
    ``LARGE_BLOCK_LU_MAX_WORK`` takes the shift-invert route; one of at most
    ``LARGE_BLOCK_KRYLOV_MAX_VEHICLES`` vehicles the matrix-vector route; any
    other is refused. A named ``method`` is checked against the same limits.

    Parameters
    ----------
    L_block : scipy.sparse matrix, shape (k, k)
    sink : bool
        Whether no arc leaves the block (it then has a structural eigenvalue 0).
    method : {"auto", "circulant", "shift-invert", "krylov"}

    Returns
    -------
    LargeBlockPlan

    Raises
    ------
    LimitError
        When no route fits; the message names the size, the limit and the rule.
    GraphError
        ``L_block`` is not a block of a Laplacian, or ``method="circulant"`` for a
        block that is not circulant.

    Examples
    --------
    >>> import scipy.sparse as sps
    >>> k = 3000
    >>> i = np.arange(k)
    >>> A = sps.csr_matrix((np.ones(k), (i, (i + 1) % k)), shape=(k, k))
    >>> L = sps.identity(k, format="csr") - A
    >>> plan_large_block(L, sink=True).route, plan_large_block(L, True, "shift-invert").bandwidth
    ('circulant', 1)
    """
    if method not in METHODS:
        raise GraphError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    L = _checked_block(L_block, sink)
    k = L.shape[0]
    if k > LARGE_BLOCK_MAX_VEHICLES:
        raise _refuse(k, f"more than limits.LARGE_BLOCK_MAX_VEHICLES = "
                         f"{LARGE_BLOCK_MAX_VEHICLES} (the largest block any route attempts)")
    symmetric = abs(L - L.T).max() == 0
    circulant = circulant_structure(L, sink) if method in ("auto", "circulant") else None
    if method == "circulant" and circulant is None:
        raise GraphError(f"block of {k} vehicles is not circulant in the labellings tried "
                         "(its own order, or along arcs of one weight)")
    q = _grounded(L, sink)[1]
    band = _rcm(L[q][:, q].tocsr())[1]
    n = q.size
    entries = float(n) * (3 * band + 2)
    work = float(n) * band * band

    def plan(route: str, reason: str) -> LargeBlockPlan:
        return LargeBlockPlan(k, bool(sink), route, bool(symmetric), band, entries, work,
                              circulant, reason)

    if circulant is not None:
        return plan("circulant", "the block is circulant: its eigenvalues are known in "
                                 "closed form")
    lu_fits = entries <= LARGE_BLOCK_LU_MAX_ENTRIES and work <= LARGE_BLOCK_LU_MAX_WORK
    lu_rule = (f"bandwidth {band} after reverse Cuthill-McKee gives LU factors of at most "
               f"{entries:.3g} entries (limits.LARGE_BLOCK_LU_MAX_ENTRIES = "
               f"{LARGE_BLOCK_LU_MAX_ENTRIES:.3g}) and work k beta^2 = {work:.3g} "
               f"(limits.LARGE_BLOCK_LU_MAX_WORK = {LARGE_BLOCK_LU_MAX_WORK:.3g})")
    krylov_fits = k <= LARGE_BLOCK_KRYLOV_MAX_VEHICLES
    krylov_rule = (f"the matrix-vector route takes at most "
                   f"limits.LARGE_BLOCK_KRYLOV_MAX_VEHICLES = {LARGE_BLOCK_KRYLOV_MAX_VEHICLES} "
                   "vehicles")
    if n < _SMALLEST:
        raise _refuse(k, f"the sparse routes need at least {_SMALLEST + int(sink)} vehicles "
                         "(ARPACK asks for a few more dimensions than eigenvalues); use the "
                         "dense block spectrum")
    if method in ("auto", "shift-invert") and lu_fits:
        return plan("shift-invert", f"the {lu_rule}")
    if method == "shift-invert":
        raise _refuse(k, f"the shift-invert route does not fit: {lu_rule}")
    if krylov_fits:
        why = "asked for" if method == "krylov" else f"no LU fits ({lu_rule})"
        return plan("krylov", f"matrix-vector Arnoldi: {why}")
    if method == "krylov":
        raise _refuse(k, krylov_rule)
    raise _refuse(k, f"no sparse route fits: it is not a recognised circulant, the {lu_rule} "
                     f"exceed a limit, and {krylov_rule}")


# --------------------------------------------------------------------------- the deflated block
class _Deflated:
    """``W``: ``L11`` of a sink block (its structural zero removed), else ``L_XX`` itself."""

    def __init__(self, L: sps.csr_matrix, sink: bool) -> None:
        self.L = L
        self.k = L.shape[0]
        self.sink = sink
        self.p, self.q = _grounded(L, sink)
        self.n = self.q.size
        self.Lqq = L[self.q][:, self.q].tocsr() if sink else L
        if sink:
            row = L[self.p][:, self.q].tocoo()
            self.r_idx, self.r_val = row.col.astype(np.int64), row.data.copy()
        else:
            self.r_idx, self.r_val = np.zeros(0, dtype=np.int64), np.zeros(0)

    def r_dot(self, y: np.ndarray) -> Any:
        return self.r_val @ y[self.r_idx]

    def matvec(self, y: np.ndarray) -> np.ndarray:
        out = self.Lqq @ y
        if self.sink:
            out = out - self.r_dot(y)
        return out

    def lift(self, Y: np.ndarray, mu: np.ndarray) -> np.ndarray:
        """Eigenvectors of ``L_XX`` from eigenvectors (columns of Y) of W."""
        if not self.sink:
            return Y
        c = (self.r_val @ Y[self.r_idx]) / mu
        X = np.empty((self.k, Y.shape[1]), dtype=np.result_type(Y, c))
        X[self.p] = c
        X[self.q] = Y + c
        return X

    def residuals(self, Y: np.ndarray, mu: np.ndarray) -> np.ndarray:
        """``||L_XX x - mu x|| / ||x||`` for the lifted eigenvectors."""
        X = self.lift(Y, mu)
        R = self.L @ X - X * mu
        return np.linalg.norm(R, axis=0) / np.linalg.norm(X, axis=0)


class _ShiftInvert:
    """Solves with ``W - z I`` from the sparse LU of the grounded block (RCM order, NATURAL)."""

    def __init__(self, W: _Deflated, scale: float) -> None:
        self.W = W
        self.scale = scale
        self.perm, self.band = _rcm(W.Lqq)
        self.Bp = W.Lqq[self.perm][:, self.perm].tocsc()
        self._cache: dict[complex, Callable[[np.ndarray], np.ndarray]] = {}
        self.factorizations = 0

    def _factor(self, z: complex) -> Callable[[np.ndarray], np.ndarray]:
        n = self.W.n
        shifted = self.Bp - z * sps.identity(n, format="csc") if z != 0 else self.Bp
        lu = splu(sps.csc_matrix(shifted), permc_spec="NATURAL")
        self.factorizations += 1
        perm = self.perm

        real = lu.L.dtype.kind != "c"

        def solve_b(f: np.ndarray) -> np.ndarray:
            out = np.empty(n, dtype=np.result_type(f, lu.L.dtype))
            g = f[perm]
            if real and g.dtype.kind == "c":
                out[perm] = lu.solve(np.ascontiguousarray(g.real)) \
                    + 1j * lu.solve(np.ascontiguousarray(g.imag))
            else:
                out[perm] = lu.solve(np.ascontiguousarray(g, dtype=out.dtype))
            return out

        if not self.W.sink:
            return solve_b
        g = solve_b(np.ones(n, dtype=lu.L.dtype))
        denom = 1.0 - self.W.r_dot(g)
        if abs(denom) <= 1e-13 * (1.0 + abs(self.W.r_val) @ np.abs(g[self.W.r_idx])):
            raise RuntimeError("shift is an eigenvalue of L11")

        def solve(f: np.ndarray) -> np.ndarray:
            h = solve_b(f)
            return h + g * (self.W.r_dot(h) / denom)

        return solve

    def solver(self, z: complex) -> tuple[complex, Callable[[np.ndarray], np.ndarray]]:
        """The shift actually used (nudged off an exact eigenvalue) and ``(W - z I)^-1``."""
        z = complex(z)
        if z.imag == 0:
            z = complex(z.real, 0.0)
        if z in self._cache:
            return z, self._cache[z]
        for attempt in range(3):
            try:
                solve = self._factor(z if z.imag else z.real)
                break
            except RuntimeError:  # exactly singular: z is an eigenvalue
                if attempt == 2:
                    raise
                z = z + (1e-7 * self.scale) * (1 + 1j)
        if len(self._cache) >= 2:
            self._cache.pop(next(iter(self._cache)))
        self._cache[z] = solve
        return z, solve


# --------------------------------------------------------------------------- ARPACK
@functools.cache
def _blas_thread_controls() -> tuple[tuple[Any, Any], ...]:
    """``(get, set)`` of the thread count of each OpenBLAS that numpy and scipy ship, if any.

    The wheels bundle OpenBLAS next to the package (``scipy.libs``, ``numpy.libs``
    or ``.dylibs``); a build without it (another BLAS) has none, and nothing is changed.
    """
    import numpy
    import scipy

    names = (("scipy_openblas_get_num_threads", "scipy_openblas_set_num_threads"),
             ("scipy_openblas_get_num_threads64_", "scipy_openblas_set_num_threads64_"),
             ("openblas_get_num_threads", "openblas_set_num_threads"))
    found = []
    for package in (scipy, numpy):
        here = os.path.dirname(package.__file__)
        folders = (os.path.join(os.path.dirname(here), f"{package.__name__}.libs"),
                   os.path.join(here, ".dylibs"))
        for path in sorted(p for folder in folders for p in glob.glob(
                os.path.join(folder, "*openblas*"))):
            try:
                lib = ctypes.CDLL(path)
            except OSError:
                continue
            for get_name, set_name in names:
                get, put = getattr(lib, get_name, None), getattr(lib, set_name, None)
                if get is not None and put is not None:
                    get.restype, get.argtypes = ctypes.c_int, []
                    put.restype, put.argtypes = None, [ctypes.c_int]
                    found.append((get, put))
                    break
    return tuple(found)


@contextlib.contextmanager
def _one_blas_thread() -> Iterator[None]:
    """Run BLAS on one thread inside the block, and restore the thread counts after it.

    ARPACK's BLAS calls are small (n x ncv); OpenBLAS's worker threads only add
    waiting to them, and far more when the cores are shared (measured: 2.2 s on
    one thread, 15.6 s on two, for a 1,000-vehicle block on a loaded 2-core machine).
    """
    controls = _blas_thread_controls()
    previous = [(get(), put) for get, put in controls]
    try:
        for _, put in previous:
            put(1)
        yield
    finally:
        for count, put in previous:
            put(count)


@dataclass
class _Runs:
    """Bookkeeping of the eigen-solves (how many, how many left unconverged)."""

    l_runs: int = 0
    m_runs: int = 0
    unconverged: int = 0


def _arnoldi(matvec: Callable[[np.ndarray], np.ndarray], n: int, dtype: Any, nev: int,
             which: str, tol: float, rng: np.random.Generator, runs: _Runs,
             maxiter: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """ARPACK (``eigs``) on an operator given by its matvec; partial results if unconverged."""
    nev = max(1, min(nev, n - 2))
    ncv = min(n, max(2 * nev + 1, 20))
    op = LinearOperator((n, n), matvec=matvec, dtype=dtype)
    v0 = rng.standard_normal(n)
    if np.dtype(dtype).kind == "c":
        v0 = v0 + 1j * rng.standard_normal(n)
    try:
        values, vectors = eigs(op, k=nev, which=which, v0=v0, ncv=ncv, tol=tol,
                               maxiter=maxiter or LARGE_BLOCK_ARNOLDI_MAXITER)
    except ArpackNoConvergence as exc:
        runs.unconverged += 1
        values, vectors = exc.eigenvalues, exc.eigenvectors
    return np.asarray(values, dtype=np.complex128), np.asarray(vectors)


class _Found:
    """Eigenvalues of ``L_XX`` found so far (with residuals), and closed-loop ones from M."""

    def __init__(self, W: _Deflated, a: float, b: float, norm: float) -> None:
        self.W, self.a, self.b, self.norm = W, a, b, norm
        self.mu: list[np.ndarray] = []
        self.res: list[np.ndarray] = []
        self.from_m: list[np.ndarray] = []
        self.rank: list[np.ndarray] = []
        self.lam: list[np.ndarray] = []
        self.lam_res: list[np.ndarray] = []

    def add(self, mu: np.ndarray, Y: np.ndarray, rank: float, from_m: bool = False) -> None:
        """Add eigenpairs of W; ``rank`` (the tolerance they were computed to) orders duplicates."""
        if mu.size == 0:
            return
        keep = mu != 0
        mu, Y = mu[keep], Y[:, keep]
        res = self.W.residuals(Y, mu)
        good = res <= _RESIDUAL_RTOL * self.norm
        self.mu.append(mu[good])
        self.res.append(res[good])
        self.from_m.append(np.full(int(np.count_nonzero(good)), from_m))
        self.rank.append(np.full(int(np.count_nonzero(good)), float(rank)))

    def add_closed_loop(self, lam: np.ndarray, V: np.ndarray, rank: float) -> None:
        """Eigenpairs of M: keep the converged ones, and their mu as eigenvalues of L."""
        if lam.size == 0:
            return
        n = self.W.n
        V1, V2 = V[:n], V[n:]
        WV1 = np.column_stack([self.W.matvec(V1[:, i]) for i in range(V1.shape[1])])
        R = np.vstack([V2 - V1 * lam, -self.b * WV1 - self.a * V2 - V2 * lam])
        res = np.linalg.norm(R, axis=0) / np.linalg.norm(V, axis=0)
        scale = max(1.0, self.a, math.sqrt(self.b * self.norm))
        good = res <= _RESIDUAL_RTOL * scale
        self.lam.append(lam[good])
        self.lam_res.append(res[good])
        mu = -(lam * (lam + self.a)) / self.b
        self.add(mu[good], V1[:, good], 1.0 + rank, from_m=True)  # the mu of L itself first

    def eigenvalues(self, only_l: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Distinct eigenvalues found (closed under conjugation) and their residuals."""
        if not self.mu:
            return np.zeros(0, dtype=np.complex128), np.zeros(0)
        mu = np.concatenate(self.mu)
        res = np.concatenate(self.res)
        rank = np.concatenate(self.rank)
        if only_l:
            keep = ~np.concatenate(self.from_m)
            mu, res, rank = mu[keep], res[keep], rank[keep]
        return _distinct(np.concatenate([mu, mu.conj()]), np.concatenate([res, res]),
                         _SAME_RTOL * self.norm, np.concatenate([rank, rank]))

    def closed_loop(self) -> tuple[np.ndarray, np.ndarray]:
        if not self.lam:
            return np.zeros(0, dtype=np.complex128), np.zeros(0)
        lam = np.concatenate(self.lam)
        res = np.concatenate(self.lam_res)
        return _distinct(np.concatenate([lam, lam.conj()]), np.concatenate([res, res]),
                         _SAME_RTOL * max(1.0, self.a, math.sqrt(self.b * self.norm)))


def _distinct(values: np.ndarray, res: np.ndarray, tol: float,
              rank: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Merge values closer than ``tol``, in canonical order.

    Of each group the value of smallest ``rank`` (the tolerance it was computed
    to), then of smallest residual, is kept.
    """
    order = np.lexsort((res, np.zeros(res.size) if rank is None else rank))
    kept: list[int] = []
    for i in order.tolist():
        if not kept or np.min(np.abs(values[kept] - values[i])) > tol:
            kept.append(i)
    values, res = values[kept], res[kept]
    values = np.where(values.imag == 0, values.real + 0j, values)
    canon = np.lexsort((values.imag, values.real))
    return values[canon], res[canon]


# --------------------------------------------------------------------------- geometry of (17)
def _gershgorin(L: sps.csr_matrix) -> dict[str, float]:
    """Rigorous bounds from the Gershgorin discs of the rows and of the columns."""
    absolute = abs(L)
    centre = L.diagonal()
    rows = np.asarray(absolute.sum(axis=1)).ravel() - np.abs(centre)
    cols = np.asarray(absolute.sum(axis=0)).ravel() - np.abs(centre)

    def ratio_bound(r: np.ndarray) -> float:
        if np.any(r > centre * (1 + _GERSHGORIN_SLACK)):
            return math.inf  # a disc reaches Re < 0: no bound from these discs
        r = np.minimum(r, centre)
        bound = 2 * r * r / (centre + np.sqrt((centre - r) * (centre + r)))
        return float(np.max(bound))

    return {
        "rhs_upper": min(ratio_bound(rows), ratio_bound(cols)) * (1 + _GERSHGORIN_SLACK),
        "im_max": float(min(rows.max(), cols.max())),
        "re_max": float(min((centre + rows).max(), (centre + cols).max())),
        "norm": float(np.max(np.asarray(absolute.sum(axis=0)).ravel())),
    }


def _imaginary_extent(L: sps.csr_matrix, bound: float,
                      rng: np.random.Generator) -> float:
    """About ``max |Im mu|``: the norm of the skew part (its numerical range), a heuristic scale.

    The numerical range of ``L_XX`` contains its spectrum; its extent along the
    imaginary axis is the 2-norm of ``K = (L - L^T) / 2``, estimated by Lanczos
    on ``-K^2`` (loose tolerance: it only places the shifts).
    """
    K = ((L - L.T) * 0.5).tocsr()
    if K.nnz == 0:
        return 0.0
    n = L.shape[0]
    op = LinearOperator((n, n), matvec=lambda x: -(K @ (K @ x)), dtype=np.float64)
    try:
        value = eigsh(op, k=1, which="LA", v0=rng.standard_normal(n), tol=1e-3,
                      maxiter=200, ncv=min(n, 20), return_eigenvectors=False)
        extent = math.sqrt(max(float(value[0]), 0.0)) * 1.05
    except ArpackNoConvergence as exc:
        values = exc.eigenvalues
        extent = math.sqrt(max(float(np.max(values.real)), 0.0)) * 1.2 if values.size else bound
    return min(extent, bound) if extent > 0 else bound


def _support_points(L: sps.csr_matrix, degrees: np.ndarray,
                    rng: np.random.Generator) -> list[complex]:
    """Points of the boundary of the numerical range of ``L_XX`` with outward normal ``phi``.

    The numerical range contains the spectrum, and for a normal block its
    boundary is the convex hull of the spectrum, whose upper-left part holds the
    critical eigenvalue of (17) (it maximises a convex function's level). For a
    direction ``phi`` the support point is ``u^H L u`` for the top eigenvector u
    of the Hermitian part of ``exp(-i phi) L``, ``cos(phi) S - i sin(phi) K``
    (Lanczos, loose tolerance: the points only place shifts). Upper half-plane.
    """
    S = ((L + L.T) * 0.5).tocsr()
    K = ((L - L.T) * 0.5).tocsr()
    n = L.shape[0]
    points = []
    for phi in np.radians(degrees).tolist():
        c, s = math.cos(phi), math.sin(phi)
        op = LinearOperator((n, n), matvec=lambda x, c=c, s=s: c * (S @ x) - 1j * s * (K @ x),
                            dtype=np.complex128)
        v0 = rng.standard_normal(n) + 1j * rng.standard_normal(n)
        try:
            _, U = eigsh(op, k=1, which="LA", v0=v0, tol=1e-3, maxiter=30, ncv=min(n, 20))
        except ArpackNoConvergence as exc:
            U = exc.eigenvectors
        if U.size == 0:
            continue
        u = U[:, 0]
        z = complex(np.vdot(u, L @ u) / np.vdot(u, u))
        points.append(complex(z.real, abs(z.imag)))
    return points


def _ratios(mu: np.ndarray) -> np.ndarray:
    return im2_over_re(mu)


def _roots(mu: np.ndarray, a: float, b: float) -> np.ndarray:
    if mu.size == 0:
        return np.zeros(0, dtype=np.complex128)
    l1, l2 = quadratic_roots(mu, a, b)
    return np.concatenate([l1, l2])


def _abscissa(lam: np.ndarray) -> float:
    return float(np.max(lam.real)) if lam.size else -math.inf


def _critical(mu: np.ndarray) -> tuple[float, complex | None]:
    if mu.size == 0:
        return 0.0, None
    ratios = _ratios(mu)
    i = int(np.argmax(ratios))
    if ratios[i] <= 0:
        return 0.0, None
    value = complex(mu[i])
    return float(ratios[i]), complex(value.real, abs(value.imag))


# --------------------------------------------------------------------------- searches
def _search_shift_invert(W: _Deflated, a: float, b: float, geometry: dict[str, float],
                         symmetric: bool, nev: int, shifts: int, rounds: int, tol: float,
                         rng: np.random.Generator, found: _Found, runs: _Runs) -> int:
    """Shift-invert Arnoldi on W and on M; returns the number of factorizations.

    A scanning shift far from a dense part of the spectrum (a ring's curve) sees
    many eigenvalues at about the same distance, and ARPACK does not converge
    there in useful time. Each scanning shift is therefore *aimed*: a short run
    to a loose tolerance locates the spectrum near the shift, and an accurate run
    follows at the rough eigenvalue that matters most (largest ratio for L,
    largest real part for M), where the nearest eigenvalues are well separated.
    """
    si = _ShiftInvert(W, geometry["norm"])
    n = W.n

    def on_l(z: complex, count: int, run_tol: float, maxiter: int | None) -> np.ndarray:
        z, solve = si.solver(z)
        dtype = np.float64 if z.imag == 0 else np.complex128
        theta, Y = _arnoldi(solve, n, dtype, count, "LM", run_tol, rng, runs, maxiter=maxiter)
        runs.l_runs += 1
        ok = theta != 0
        mu = z + 1 / theta[ok]
        if run_tol <= tol:  # the rough values of an aiming run only place the next shift
            found.add(mu, Y[:, ok], run_tol)
        return mu

    def on_m(sigma: complex, count: int, run_tol: float, maxiter: int | None) -> np.ndarray:
        z, solve = si.solver(-sigma * (a + sigma) / b)
        # a nudged shift: recover sigma from z = -sigma (a + sigma) / b (the root near sigma)
        roots = np.roots([1.0, a, b * z])
        sigma = complex(roots[int(np.argmin(np.abs(roots - sigma)))])
        if sigma.imag == 0 and z.imag == 0:
            sigma = sigma.real

        def matvec(v: np.ndarray) -> np.ndarray:
            y1, y2 = v[:n], v[n:]
            x1 = solve(y2 + (a + sigma) * y1) * (-1.0 / b)
            return np.concatenate([x1, y1 + sigma * x1])

        dtype = np.float64 if isinstance(sigma, float) else np.complex128
        theta, V = _arnoldi(matvec, 2 * n, dtype, count, "LM", run_tol, rng, runs,
                            maxiter=maxiter)
        runs.m_runs += 1
        ok = theta != 0
        lam = sigma + 1 / theta[ok]
        if run_tol <= tol:
            found.add_closed_loop(lam, V[:, ok], run_tol)
        return lam

    def aimed_l(z: complex) -> None:
        rough = on_l(z, nev, _AIM_TOL, _AIM_MAXITER)
        if rough.size:
            on_l(rough[int(np.argmax(_ratios(rough)))], nev, tol, _SCAN_MAXITER)

    def aimed_m(sigma: complex) -> None:
        rough = on_m(sigma, nev, _AIM_TOL, _AIM_MAXITER)
        if rough.size:
            on_m(rough[int(np.argmax(rough.real))], nev, tol, _SCAN_MAXITER)

    on_l(0.0, max(nev, 12), 0.0, None)  # the eigenvalues nearest 0, to full accuracy
    height = 0.0 if symmetric else _imaginary_extent(W.L, geometry["im_max"], rng)
    if not symmetric:
        right = geometry["re_max"]
        t, crit = _critical(found.eigenvalues()[0])
        t = t if t > 0 else a * a / b
        for y in (height * np.arange(1, shifts + 1) / shifts).tolist():
            aimed_l(complex(min(y * y / t, right), y))
        for z in _support_points(W.L, 90.0 + 90.0 * (np.arange(shifts) + 0.5) / shifts, rng):
            aimed_l(z)
        for _ in range(rounds):  # local search around the critical eigenvalue
            t_new, crit = _critical(found.eigenvalues()[0])
            if crit is None:
                break
            for f in (0.9, 1.1):
                y = crit.imag * f
                on_l(complex(min(y * y / t_new, right), y), nev, tol, _SCAN_MAXITER)
            on_l(crit, nev, tol, _SCAN_MAXITER)
            if _critical(found.eigenvalues()[0])[0] <= t_new * (1 + 1e-12):
                break
    # M = [[0, I], [-b W, -a I]]: at 0, right of the predicted rightmost eigenvalue (by half
    # its distance to the nearest other one, so that it is the nearest to the shift), and at
    # aimed shifts on the imaginary axis
    on_m(0.0, nev, tol, None)
    predicted = _roots(found.eigenvalues(only_l=True)[0], a, b)
    if predicted.size > 1:
        i = int(np.argmax(predicted.real))
        top = predicted[i]
        gap = float(np.min(np.abs(np.delete(predicted, i) - top)))
        gap = gap if gap > 0 else 1e-8 * max(1.0, abs(top))
        on_m(complex(top.real + 0.5 * gap, abs(top.imag)), nev, tol, _SCAN_MAXITER)
    if not symmetric:
        omega_max = min(b * height / a, math.sqrt(b * geometry["re_max"]))
        for w in (omega_max * np.arange(1, shifts + 1) / shifts).tolist():
            aimed_m(complex(0.0, w))
    return si.factorizations


def _search_krylov(W: _Deflated, a: float, b: float, symmetric: bool, nev: int, rounds: int,
                   tol: float, rng: np.random.Generator, found: _Found, runs: _Runs) -> None:
    """Arnoldi with matrix-vector products only, on W (extremes) and on M (rightmost)."""
    n = W.n

    def on_l(which: str, phi: float | None = None) -> None:
        if phi is None:
            values, Y = _arnoldi(W.matvec, n, np.float64, nev, which, tol, rng, runs)
            found.add(values, Y, tol)
        else:
            turn = np.exp(-1j * phi)
            values, Y = _arnoldi(lambda y: turn * W.matvec(y), n, np.complex128, nev, "LR",
                                 tol, rng, runs)
            found.add(values / turn, Y, tol)
        runs.l_runs += 1

    on_l("SR")
    if not symmetric:
        on_l("LI")
        for degrees in (112.5, 135.0, 157.5):
            on_l("LR", math.radians(degrees))
        for _ in range(rounds):
            t, crit = _critical(found.eigenvalues()[0])
            if crit is None:
                break
            on_l("LR", math.atan2(2 * crit.imag / t, -1.0))  # outward normal of the parabola
            if _critical(found.eigenvalues()[0])[0] <= t * (1 + 1e-12):
                break

    def m_matvec(v: np.ndarray) -> np.ndarray:
        y1, y2 = v[:n], v[n:]
        return np.concatenate([y2, -b * W.matvec(y1) - a * y2])

    lam, V = _arnoldi(m_matvec, 2 * n, np.float64, nev, "LR", tol, rng, runs)
    runs.m_runs += 1
    found.add_closed_loop(lam, V, tol)


# --------------------------------------------------------------------------- the result
@dataclass(frozen=True)
class LargeBlockAnalysis:
    """The eigenvalues of one block that decide (17) and Hurwitz, and what they guarantee.

    All arrays are read-only. The closed-loop eigenvalues are those of the
    block's ``mu`` (two roots each); the eigenvalue ``-a`` of (20) belongs to
    the whole fleet, not to a block.

    Attributes
    ----------
    size : int
        Number of vertices k of the block.
    sink : bool
        Whether the block is a sink (its structural 0 is excluded everywhere).
    a, b : float
        The gains.
    method : str
        The route and the work done (shifts, factorizations, ARPACK runs).
    eigenvalues : numpy.ndarray of complex
        The nonzero eigenvalues of ``L_XX`` computed (closed under conjugation,
        canonical order): for a circulant block a selection (those nearest 0,
        of largest ratio, of largest ``|Im|`` and giving the rightmost roots).
    residuals : numpy.ndarray of float
        ``||L_XX x - mu x|| / ||x||`` of each eigenpair.
    complete : bool
        Whether ``rhs`` and the abscissa were taken over the whole spectrum
        (circulant closed form) rather than over ``eigenvalues``.
    rhs : float
        ``max Im(mu)^2 / Re(mu)`` (0 when every mu found is real).
    critical : complex or None
        The eigenvalue attaining ``rhs`` (upper half-plane), None when ``rhs = 0``.
    b_max : float
        ``a^2 / rhs`` (``inf`` when ``rhs = 0``).
    holds : bool
        Whether ``a^2 / b > rhs``, decided exactly on the floats.
    rhs_upper : float
        Rigorous upper bound on the true ``rhs`` (Gershgorin discs); ``inf`` when
        the discs give none.
    rightmost : numpy.ndarray of complex
        The rightmost closed-loop eigenvalues found, by decreasing real part.
    abscissa : float
        Largest real part of a closed-loop eigenvalue found (both searches).
    abscissa_l : float
        The same from the roots of the ``mu`` found by the searches on ``L``.
    abscissa_m : float or None
        The same from the eigenvalues of ``M`` computed directly (None for the
        circulant route, where it is exact from the closed form).
    agree : bool
        ``abscissa_l`` and ``abscissa_m`` agree (always True for the closed form).
    hurwitz : bool
        ``abscissa < 0``: every closed-loop eigenvalue of the block found is stable.
    certified : bool
        The verdicts ``holds`` and ``hurwitz`` are certain (up to rounding): circulant,
        symmetric, or ``a^2 / b > rhs_upper``.
    max_residual : float
        Largest residual of an eigenpair of ``L_XX`` used.
    m_residual : float
        Largest residual ``||M v - lambda v|| / ||v||`` of an eigenpair of M used (0 if none).
    guarantee : str
        What the numbers guarantee, in plain words.
    """

    size: int
    sink: bool
    a: float
    b: float
    method: str
    eigenvalues: np.ndarray
    residuals: np.ndarray
    complete: bool
    rhs: float
    critical: complex | None
    b_max: float
    holds: bool
    rhs_upper: float
    rightmost: np.ndarray
    abscissa: float
    abscissa_l: float
    abscissa_m: float | None
    agree: bool
    hurwitz: bool
    certified: bool
    max_residual: float
    m_residual: float
    guarantee: str


def _condition(rhs: float, a: float, b: float) -> tuple[bool, float]:

    c = condition17_from_rhs(rhs, a, b)
    return bool(c.holds), float(c.b_max)


def _top(lam: np.ndarray, count: int = _SHOWN) -> np.ndarray:
    order = np.argsort(-lam.real, kind="stable")[:count]
    return lam[order]


def _analyse_circulant(L: sps.csr_matrix, plan: LargeBlockPlan, a: float,
                       b: float) -> LargeBlockAnalysis:
    circ = plan.circulant
    assert circ is not None
    k = circ.size
    j = np.arange(1, k) if plan.sink else np.arange(k)
    mu = circ.eigenvalue(j)
    ratios = _ratios(mu)
    i = int(np.argmax(ratios))
    rhs = float(ratios[i]) if ratios[i] > 0 else 0.0
    critical = complex(mu[i].real, abs(mu[i].imag)) if rhs > 0 else None
    lam = _roots(mu, a, b)
    right = np.maximum(*lam.reshape(2, -1).real)
    pick = np.unique(np.concatenate([
        np.argsort(np.abs(mu), kind="stable")[:_SHOWN],
        np.argsort(-ratios, kind="stable")[:_SHOWN],
        np.argsort(-np.abs(mu.imag), kind="stable")[:_SHOWN],
        np.argsort(-right, kind="stable")[:_SHOWN]]))
    X = np.column_stack([circ.eigenvector(int(j[p])) for p in pick.tolist()])
    residual = np.linalg.norm(L @ X - X * mu[pick], axis=0) / np.linalg.norm(X, axis=0)
    chosen = mu[pick]
    order = np.lexsort((chosen.imag, chosen.real))
    rightmost = _top(lam)
    abscissa = float(np.max(right))
    holds, b_max = _condition(rhs, a, b)
    worst = float(np.max(residual))
    shifts = ", ".join(f"{s}: {w:g}" for s, w in zip(circ.shifts.tolist(),
                                                    circ.weights.tolist(), strict=True))
    guarantee = (f"the block is circulant in the labelling found (checked arc by arc; shifts "
                 f"and weights {shifts}"
                 + (f", {circ.extra:g} leaving every vertex" if circ.extra else "")
                 + f"): all its {j.size} eigenvalues are given by the closed form, so rhs, "
                 "b_max, the abscissa and both verdicts are exact up to rounding; the "
                 f"Fourier eigenvectors of the eigenvalues listed have residuals <= {worst:.1e}")
    return LargeBlockAnalysis(
        size=k, sink=plan.sink, a=a, b=b,
        method=f"circulant closed form ({circ.shifts.size} shift"
               f"{'s' if circ.shifts.size > 1 else ''})",
        eigenvalues=readonly(chosen[order]), residuals=readonly(residual[order]),
        complete=True, rhs=rhs, critical=critical, b_max=b_max, holds=holds,
        rhs_upper=_gershgorin(L)["rhs_upper"], rightmost=readonly(rightmost),
        abscissa=abscissa, abscissa_l=abscissa, abscissa_m=None, agree=True,
        hurwitz=abscissa < 0, certified=True, max_residual=worst, m_residual=0.0,
        guarantee=guarantee)


def large_block_analysis(L_block: Any, sink: bool, a: float, b: float, *,
                         method: str = "auto", nev: int = 8, shifts: int = 6,
                         rounds: int = 4, tol: float | None = None,
                         seed: int = 0) -> LargeBlockAnalysis:
    """Decide (17) and the Hurwitz verdict for one large sparse strongly connected block.

    Parameters
    ----------
    L_block : scipy.sparse matrix, shape (k, k)
        The diagonal block ``L_XX`` (e.g. from :func:`sparse_block_laplacian`);
        its off-diagonal entries are ``-w <= 0`` and its diagonal the full
        out-degree (rows sum to 0 for a sink block, to >= 0 otherwise).
    sink : bool
        Whether no arc leaves the block: its structural eigenvalue 0 is removed.
    a, b : float
        The coordination gains, ``a, b > 0``.
    method : {"auto", "circulant", "shift-invert", "krylov"}, optional
        The route (see the module notes); ``"auto"`` takes the first that fits.
    nev : int, optional
        Eigenvalues asked of ARPACK per shift or target (12 at least near 0).
    shifts : int, optional
        Shifts on the parabola (L) and on the imaginary axis (M) of the shift-invert route.
    rounds : int, optional
        Most rounds of the local search around the critical eigenvalue.
    tol : float, optional
        ARPACK's relative tolerance (default 1e-10 for shift-invert, 1e-8 otherwise).
    seed : int, optional
        Seed of ARPACK's start vectors (the result is reproducible).

    Returns
    -------
    LargeBlockAnalysis

    Raises
    ------
    LimitError
        No route fits the block within the limits (see :func:`plan_large_block`).
    GraphError
        ``L_block`` is not a block of a Laplacian consistent with ``sink``.
    GainsError
        ``a`` or ``b`` is not finite and > 0.

    Examples
    --------
    A directed ring of 1,000 vehicles: its ratio ``1 + cos(2 pi / k)`` is closest to 2
    at the eigenvalues nearest 0.

    >>> import scipy.sparse as sps
    >>> k = 1000
    >>> i = np.arange(k)
    >>> L = sps.identity(k, format="csr") - sps.csr_matrix((np.ones(k), (i, (i + 1) % k)),
    ...                                                    shape=(k, k))
    >>> r = large_block_analysis(L, True, 2.0, 1.0)
    >>> r.method, round(r.rhs, 9), round(r.b_max, 9), r.holds, r.hurwitz, r.certified
    ('circulant closed form (1 shift)', 1.999980261, 2.000019739, True, True, True)
    >>> s = large_block_analysis(L, True, 2.0, 1.0, method="shift-invert")
    >>> abs(s.rhs - r.rhs) < 1e-9, abs(s.abscissa - r.abscissa) < 1e-9, s.agree
    (True, True, True)
    """
    a = positive_finite("a", a, GainsError)
    b = positive_finite("b", b, GainsError)
    plan = plan_large_block(L_block, bool(sink), method)
    L = _checked_block(L_block, bool(sink))
    if plan.route == "circulant":
        return _analyse_circulant(L, plan, a, b)
    with _one_blas_thread():
        return _analyse_sparse(L, plan, a, b, nev, shifts, rounds, tol, seed)


def _analyse_sparse(L: sps.csr_matrix, plan: LargeBlockPlan, a: float, b: float, nev: int,
                    shifts: int, rounds: int, tol: float | None,
                    seed: int) -> LargeBlockAnalysis:
    """The shift-invert and matrix-vector routes of :func:`large_block_analysis`."""
    sink = plan.sink
    geometry = _gershgorin(L)
    W = _Deflated(L, bool(sink))
    rng = np.random.default_rng(seed)
    found = _Found(W, a, b, geometry["norm"])
    runs = _Runs()
    if plan.route == "shift-invert":
        factorizations = _search_shift_invert(W, a, b, geometry, plan.symmetric, nev, shifts,
                                              rounds, 1e-10 if tol is None else tol, rng,
                                              found, runs)
        what = (f"shift-invert Arnoldi (sparse LU, reverse Cuthill-McKee bandwidth "
                f"{plan.bandwidth}): {runs.l_runs} shifts of L, {runs.m_runs} of M, "
                f"{factorizations} factorizations")
    else:
        _search_krylov(W, a, b, plan.symmetric, nev, rounds, 1e-8 if tol is None else tol,
                       rng, found, runs)
        what = (f"Arnoldi with matrix-vector products: {runs.l_runs} targets on L, "
                f"{runs.m_runs} on M")
    if runs.unconverged:
        what += f" ({runs.unconverged} runs not fully converged: their converged pairs used)"
    mu, res = found.eigenvalues()
    if mu.size == 0:
        raise LimitError(f"block of {plan.size} vehicles stopped: no eigenvalue converged "
                         f"within limits.LARGE_BLOCK_ARNOLDI_MAXITER = "
                         f"{LARGE_BLOCK_ARNOLDI_MAXITER} restarts per run ({what})")
    mu_l = found.eigenvalues(only_l=True)[0]
    lam_m, lam_res = found.closed_loop()
    if plan.symmetric:
        mu = mu.real + 0j  # a symmetric block has a real spectrum
        rhs, critical = 0.0, None
    else:
        rhs, critical = _critical(mu)
    holds, b_max = _condition(rhs, a, b)
    lam_l = _roots(mu_l.real + 0j if plan.symmetric else mu_l, a, b)
    abscissa_l = _abscissa(lam_l)
    abscissa_m = _abscissa(lam_m) if lam_m.size else None
    every = np.concatenate([_roots(mu, a, b), lam_m])
    rightmost, _ = _distinct(every, np.zeros(every.size), _SAME_RTOL * geometry["norm"])
    rightmost = _top(rightmost)
    abscissa = _abscissa(every)
    scale = max(1.0, a, math.sqrt(b * geometry["norm"]))
    agree = abscissa_m is not None and abs(abscissa_l - abscissa_m) <= _AGREE_RTOL * scale \
        and (abscissa_l < 0) == (abscissa_m < 0)
    lhs_beats_bound = math.isfinite(geometry["rhs_upper"]) and \
        _condition(geometry["rhs_upper"], a, b)[0]
    certified = plan.symmetric or lhs_beats_bound
    worst = float(np.max(res)) if res.size else 0.0
    worst_m = float(np.max(lam_res)) if lam_res.size else 0.0
    parts = [f"each of the {mu.size} eigenvalues listed is an exact eigenvalue of L_XX + E "
             f"with ||E||_2 <= its residual (at most {worst:.1e})"]
    if plan.symmetric:
        parts.append("the block is symmetric, so every eigenvalue is real and positive: rhs = "
                     "0, (17) holds for all a, b > 0 and the block is Hurwitz, for certain; "
                     "the abscissa is the value at the smallest eigenvalues found")
    else:
        parts.append(f"rhs = {rhs:.6g} is the largest Im^2/Re among them, so up to that "
                     "backward error it is a lower bound on the true rhs and b_max an upper "
                     "bound; the Gershgorin discs bound the true rhs by "
                     f"{geometry['rhs_upper']:.6g}")
        if lhs_beats_bound:
            parts.append(f"a^2/b = {a * a / b:.6g} exceeds that bound, so (17) holds and the "
                         "block is Hurwitz for certain (up to rounding)")
        elif not holds:
            parts.append(f"(17) fails at the eigenvalue {critical:.6g} found")
        else:
            parts.append("(17) holds for every eigenvalue found, but that none was missed is "
                         "not guaranteed (the search is a heuristic)")
    parts.append(f"the abscissa from the roots of the mu found is {abscissa_l:.6g}"
                 + (f", from M directly {abscissa_m:.6g} (residuals <= {worst_m:.1e}): they "
                    + ("agree" if agree else "DISAGREE, the larger is used")
                    if abscissa_m is not None else ", M gave no converged eigenvalue"))
    return LargeBlockAnalysis(
        size=plan.size, sink=plan.sink, a=a, b=b, method=what,
        eigenvalues=readonly(mu), residuals=readonly(res), complete=False, rhs=rhs,
        critical=critical, b_max=b_max, holds=holds, rhs_upper=geometry["rhs_upper"],
        rightmost=readonly(rightmost), abscissa=abscissa, abscissa_l=abscissa_l,
        abscissa_m=abscissa_m, agree=bool(agree), hurwitz=abscissa < 0,
        certified=bool(certified), max_residual=worst, m_residual=worst_m,
        guarantee="; ".join(parts) + ".")
