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

The construction is written once (:func:`_eqs12_13`) over a number domain:
floating point (numpy, :func:`decomposition`) and exact rationals
(``DomainMatrix`` over QQ, :func:`exact_decomposition`). A domain supplies
the Laplacian, the left null vector of the sink block and the matrix
operations; ``F1`` and ``F2`` are formed as
``(I - e_k beta^T / beta_k)[:, others]`` and ``(I - 1 beta^T)[others, :]``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg
import sympy as sp
from sympy.polys.matrices import DomainMatrix

from cpfkit._arrays import readonly
from cpfkit.errors import GraphError
from cpfkit.graph.digraph import Digraph
from cpfkit.graph.spectrum import block_structure
from cpfkit.limits import DENSE_MAX_VEHICLES

__all__ = [
    "DENSE_MAX_VEHICLES",
    "Decomposition",
    "ExactDecomposition",
    "decomposition",
    "exact_decomposition",
    "exact_identities",
    "identity_residuals",
]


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


class _Float:
    """Floating point: numpy arrays; the null vector from an SVD."""

    @staticmethod
    def laplacian(graph: Digraph) -> np.ndarray:
        return np.array(graph.laplacian())

    @staticmethod
    def left_null_vector(L: np.ndarray, members: list[int]) -> Sequence[Any]:
        if len(members) == 1:
            return np.ones(1)
        _, _, vh = scipy.linalg.svd(L[np.ix_(members, members)].T)
        return vh[-1]

    @staticmethod
    def sum(values: np.ndarray) -> float:
        return values.sum()

    @staticmethod
    def column(values: Sequence[Any]) -> np.ndarray:
        return np.asarray(values, dtype=np.float64).reshape(-1, 1)

    @staticmethod
    def zero() -> float:
        return 0.0

    @staticmethod
    def eye(n: int) -> np.ndarray:
        return np.eye(n)

    @staticmethod
    def extract(M: np.ndarray, rows: list[int], cols: list[int]) -> np.ndarray:
        return M[np.ix_(rows, cols)]

    @staticmethod
    def matmul(*factors: np.ndarray) -> np.ndarray:
        out = factors[0]
        for f in factors[1:]:
            out = out @ f
        return out

    @staticmethod
    def hstack(*blocks: np.ndarray) -> np.ndarray:
        return np.hstack(blocks)

    @staticmethod
    def vstack(*blocks: np.ndarray) -> np.ndarray:
        return np.vstack(blocks)


class _Rational:
    """Exact rationals: sympy ``DomainMatrix`` over QQ (dense); an exact null space."""

    QQ = sp.QQ

    @classmethod
    def laplacian(cls, graph: Digraph) -> DomainMatrix:
        return DomainMatrix.from_Matrix(graph.laplacian_exact()).convert_to(cls.QQ)

    @staticmethod
    def left_null_vector(L: DomainMatrix, members: list[int]) -> Sequence[Any]:
        null = L.extract(members, members).transpose().nullspace()
        if null.shape[0] != 1:  # pragma: no cover - a strongly connected sink has a simple 0
            raise GraphError("the sink component's Laplacian block does not have a simple zero")
        return null.to_list()[0]

    @classmethod
    def sum(cls, values: Sequence[Any]) -> Any:
        return sum(values, cls.QQ.zero)

    @classmethod
    def column(cls, values: Sequence[Any]) -> DomainMatrix:
        return DomainMatrix([[cls.QQ.convert(v)] for v in values], (len(values), 1), cls.QQ)

    @classmethod
    def zero(cls) -> Any:
        return cls.QQ.zero

    @classmethod
    def eye(cls, n: int) -> DomainMatrix:
        return DomainMatrix.eye(n, cls.QQ).to_dense()

    @staticmethod
    def extract(M: DomainMatrix, rows: list[int], cols: list[int]) -> DomainMatrix:
        return M.extract(rows, cols)

    @staticmethod
    def matmul(*factors: DomainMatrix) -> DomainMatrix:
        out = factors[0]
        for f in factors[1:]:
            out = out * f
        return out

    @staticmethod
    def hstack(first: DomainMatrix, *others: DomainMatrix) -> DomainMatrix:
        return first.hstack(*others)

    @staticmethod
    def vstack(first: DomainMatrix, *others: DomainMatrix) -> DomainMatrix:
        return first.vstack(*others)


def _sink_members(graph: Digraph) -> list[int]:
    """0-based vertices (ascending) of the first sink component of the condensation."""
    structure = block_structure(graph)
    sink = int(np.flatnonzero(structure.components.sink)[0])
    return [int(v) for v in structure.members(sink)]


def _eqs12_13(graph: Digraph, lib: Any) -> tuple[Any, Any, Any, Any, Any, Any, Any, int]:
    """Eqs. (12)-(13) once, in the number domain ``lib``: ``L, F, F^-1, beta, F1, F2, L11, k``.

    ``beta`` is an ``(n, 1)`` column. See the module notes for the construction.
    """
    n = graph.n
    L = lib.laplacian(graph)
    members = _sink_members(graph)
    local = lib.left_null_vector(L, members)
    total = lib.sum(local)  # beta^T 1 = 1
    values = [lib.zero()] * n
    for v, x in zip(members, local, strict=True):
        values[v] = x / total
    pivot = max(members, key=lambda v: (values[v], -v))  # largest beta_k, then smallest k
    beta = lib.column(values)
    beta_T = beta.transpose()
    I = lib.eye(n)
    ones = lib.column([1] * n)
    everything = list(range(n))
    others = [i for i in everything if i != pivot]
    e_k = lib.extract(I, everything, [pivot])
    F1 = lib.extract(I - lib.matmul(e_k, beta_T / values[pivot]), everything, others)
    F2 = lib.extract(I - lib.matmul(ones, beta_T), others, everything)
    F = lib.hstack(ones, F1)
    F_inv = lib.vstack(beta_T, F2)
    L11 = lib.matmul(F2, L, F1)
    return L, F, F_inv, beta, F1, F2, L11, pivot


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
    L, F, F_inv, beta, F1, F2, L11, pivot = _eqs12_13(graph, _Float)
    arrays = (L, F, F_inv, beta.reshape(n), F1, F2, L11)
    return Decomposition(*(readonly(x, copy=False) for x in arrays), pivot)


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
    return ExactDecomposition(*_eqs12_13(graph, _Rational))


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
