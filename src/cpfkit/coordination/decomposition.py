"""The decomposition (12)-(14) of a Laplacian: F = [1 F1], F^-1 = [beta^T; F2], L11.

Construction (the paper leaves F open; this choice is explicit and exact for
rational L):

* ``beta`` is the left null vector of L with ``beta^T 1 = 1``. It is supported
  on a sink component S of the condensation (the globally reachable vertices
  when they exist; otherwise the first sink), and is found from the block
  ``L_SS`` alone.
* ``k`` (the *pivot*) is a vertex with the largest ``beta_k > 0``.
* ``F1`` has the columns ``e_i - (beta_i / beta_k) e_k`` for ``i != k``, so
  ``beta^T F1 = 0``; ``F2`` is ``I - 1 beta^T`` without row ``k``, so
  ``F2 1 = 0`` and ``F2 F1 = I``.
* ``L11 = F2 L F1``; then ``F^-1 L F = diag(0, L11)`` (13) and ``L = F1 L11 F2`` (14)
  because ``beta^T L = 0`` and ``L 1 = 0``.

When no globally reachable vertex exists the same construction still gives
(13)-(14), but L11 is singular (it keeps the other zeros of L).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
import sympy as sp
from sympy.polys.matrices import DomainMatrix

from cpfkit.errors import GraphError
from cpfkit.graph.digraph import Digraph
from cpfkit.graph.spectrum import block_matrix, block_structure

__all__ = [
    "DENSE_MAX_VEHICLES",
    "Decomposition",
    "ExactDecomposition",
    "decomposition",
    "exact_decomposition",
    "exact_identities",
    "identity_residuals",
]

#: Largest n for which dense n x n matrices (F, A_cl, ...) are formed.
DENSE_MAX_VEHICLES = 2000


def _readonly(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False
    return array


@dataclass(frozen=True)
class Decomposition:
    """Floating-point F, F^-1, beta, F1, F2 and L11 of eqs. (12)-(13), read-only.

    Attributes
    ----------
    L : numpy.ndarray, shape (n, n)
    F, F_inv : numpy.ndarray, shape (n, n)
    beta : numpy.ndarray, shape (n,)
    F1 : numpy.ndarray, shape (n, n - 1)
    F2 : numpy.ndarray, shape (n - 1, n)
    L11 : numpy.ndarray, shape (n - 1, n - 1)
    pivot : int
        0-based vertex k with the largest beta_k.
    """

    L: np.ndarray
    F: np.ndarray
    F_inv: np.ndarray
    beta: np.ndarray
    F1: np.ndarray
    F2: np.ndarray
    L11: np.ndarray
    pivot: int


def _sink_and_pivot(graph: Digraph) -> tuple[np.ndarray, np.ndarray]:
    """Members of the first sink component and its dense block L_SS."""
    structure = block_structure(graph)
    sink = int(np.flatnonzero(structure.components.sink)[0])
    return structure.members(sink), block_matrix(graph, structure, sink)


def _frames(beta: np.ndarray, pivot: int) -> tuple[np.ndarray, np.ndarray]:
    n = beta.size
    others = np.delete(np.arange(n), pivot)
    F1 = np.eye(n)[:, others]
    F1[pivot, :] = -beta[others] / beta[pivot]
    F2 = (np.eye(n) - np.outer(np.ones(n), beta))[others, :]
    return F1, F2


def decomposition(graph: Digraph) -> Decomposition:
    """The decomposition (12)-(13) of ``L`` in floating point (dense).

    Raises
    ------
    GraphError
        If ``n > DENSE_MAX_VEHICLES`` (dense matrices would not fit).

    Examples
    --------
    >>> d = decomposition(Digraph.from_edges([[1, 2], [2, 3], [3, 1]]))
    >>> d.beta.round(6).tolist(), d.L11.shape
    ([0.333333, 0.333333, 0.333333], (2, 2))
    """
    n = graph.n
    if n > DENSE_MAX_VEHICLES:
        raise GraphError(f"decomposition needs dense matrices: n must be <= "
                         f"{DENSE_MAX_VEHICLES}, got n = {n}")
    members, block = _sink_and_pivot(graph)
    if members.size == 1:
        local = np.ones(1)
    else:
        _, _, vh = scipy.linalg.svd(block.T)
        local = vh[-1]
    local = local / local.sum()
    beta = np.zeros(n)
    beta[members] = local
    pivot = int(members[np.argmax(local)])
    F1, F2 = _frames(beta, pivot)
    L = np.array(graph.laplacian())
    F = np.column_stack([np.ones(n), F1])
    F_inv = np.vstack([beta[None, :], F2])
    L11 = F2 @ L @ F1
    return Decomposition(*(_readonly(x) for x in (L, F, F_inv, beta, F1, F2, L11)), pivot)


def identity_residuals(d: Decomposition) -> dict[str, float]:
    """Max-abs residuals of the identities (13)-(14) and of ``beta^T L = 0``.

    Examples
    --------
    >>> res = identity_residuals(decomposition(Digraph.from_edges([[1, 2], [2, 1]])))
    >>> max(res.values()) < 1e-12
    True
    """
    n = d.L.shape[0]
    block = np.zeros((n, n))
    block[1:, 1:] = d.L11

    def err(x: np.ndarray) -> float:
        return float(np.max(np.abs(x))) if x.size else 0.0

    return {
        "F^-1 F = I": err(d.F_inv @ d.F - np.eye(n)),
        "F2 F1 = I": err(d.F2 @ d.F1 - np.eye(n - 1)),
        "F2 1 = 0": err(d.F2 @ np.ones(n)),
        "beta^T F1 = 0": err(d.beta @ d.F1),
        "beta^T L = 0": err(d.beta @ d.L),
        "L = F1 L11 F2": err(d.F1 @ d.L11 @ d.F2 - d.L),
        "F^-1 L F = diag(0, L11)": err(d.F_inv @ d.L @ d.F - block),
    }


@dataclass(frozen=True)
class ExactDecomposition:
    """F, F^-1, beta, F1, F2 and L11 of eqs. (12)-(13) as exact rational matrices.

    All attributes are sympy ``DomainMatrix`` over QQ (``.to_Matrix()`` gives a
    sympy ``Matrix``); ``beta`` is a column.
    """

    L: DomainMatrix
    F: DomainMatrix
    F_inv: DomainMatrix
    beta: DomainMatrix
    F1: DomainMatrix
    F2: DomainMatrix
    L11: DomainMatrix
    pivot: int


def exact_decomposition(graph: Digraph) -> ExactDecomposition:
    """The decomposition (12)-(13) of ``L`` over the rationals.

    Examples
    --------
    >>> d = exact_decomposition(Digraph.from_edges([[1, 2], [2, 3], [3, 1]]))
    >>> d.pivot, d.L11.to_Matrix()
    (0, Matrix([
    [1, -1],
    [1,  2]]))
    """
    n = graph.n
    QQ = sp.QQ
    L = DomainMatrix.from_Matrix(graph.laplacian_exact()).convert_to(QQ)
    structure = block_structure(graph)
    sink = int(np.flatnonzero(structure.components.sink)[0])
    members = [int(v) for v in structure.members(sink)]
    L_SS = L.extract(members, members)
    null = L_SS.transpose().nullspace()
    if null.shape[0] != 1:  # pragma: no cover - a strongly connected sink has a simple 0
        raise GraphError("the sink component's Laplacian block does not have a simple zero")
    local = null.to_Matrix().row(0)
    total = sum(local)
    beta_list = [QQ(0)] * n
    for v, x in zip(members, local, strict=True):
        beta_list[v] = QQ.convert(x / total)
    pivot = max(members, key=lambda v: (beta_list[v], -v))
    others = [i for i in range(n) if i != pivot]
    F1_rows = [[QQ(1) if i == c else QQ(0) for c in others] for i in range(n)]
    F1_rows[pivot] = [-beta_list[c] / beta_list[pivot] for c in others]
    F2_rows = [[(QQ(1) if r == c else QQ(0)) - beta_list[c] for c in range(n)] for r in others]
    F1 = DomainMatrix(F1_rows, (n, n - 1), QQ)
    F2 = DomainMatrix(F2_rows, (n - 1, n), QQ)
    ones = DomainMatrix([[QQ(1)] for _ in range(n)], (n, 1), QQ)
    beta = DomainMatrix([[b] for b in beta_list], (n, 1), QQ)
    F = ones.hstack(F1) if n > 1 else ones
    F_inv = beta.transpose().vstack(F2) if n > 1 else beta.transpose()
    L11 = F2 * L * F1 if n > 1 else DomainMatrix.zeros((0, 0), QQ)
    return ExactDecomposition(L, F, F_inv, beta, F1, F2, L11, pivot)


def exact_identities(d: ExactDecomposition) -> dict[str, bool]:
    """Whether each identity of (13)-(14) holds exactly (rational arithmetic).

    Examples
    --------
    >>> all(exact_identities(exact_decomposition(Digraph.from_edges([[1, 2]]))).values())
    True
    """
    QQ = sp.QQ
    n = d.L.shape[0]
    ones = DomainMatrix([[QQ(1)] for _ in range(n)], (n, 1), QQ)

    def zero(x: DomainMatrix) -> bool:
        return bool(x.is_zero_matrix)

    result = {
        "F^-1 F = I": zero(d.F_inv * d.F - DomainMatrix.eye(n, QQ).to_dense()),
        "beta^T L = 0": zero(d.beta.transpose() * d.L),
    }
    if n > 1:
        block = DomainMatrix.zeros((n, n), QQ).to_dense().to_Matrix()
        block[1:, 1:] = d.L11.to_Matrix()
        result.update({
            "F2 F1 = I": zero(d.F2 * d.F1 - DomainMatrix.eye(n - 1, QQ).to_dense()),
            "F2 1 = 0": zero(d.F2 * ones),
            "beta^T F1 = 0": zero(d.beta.transpose() * d.F1),
            "L = F1 L11 F2": zero(d.F1 * d.L11 * d.F2 - d.L),
            "F^-1 L F = diag(0, L11)": zero(
                d.F_inv * d.L * d.F - DomainMatrix.from_Matrix(block).convert_to(QQ).to_dense()),
        })
    return result
