"""The communication digraph of a fleet (Section III-A), validated and frozen.

Conventions (``CONVENTIONS.md``): vehicles are labelled 1..n; an edge ``[i, j]``
means *vehicle i receives xi_j from vehicle j* (the paper's arc (V_i, V_j),
tail i, head j). ``A[i-1, j-1] = w`` (w = 1 unless weighted), ``D = diag(A 1)``
is the *out-degree* matrix and ``L = D - A``, so ``(L xi)_i = sum_j w_ij (xi_i - xi_j)``.

Self-loops: an edge ``[i, i]`` (or a nonzero diagonal of an adjacency matrix)
is **rejected**. A vehicle does not receive from itself; a self-loop would not
change ``L = D - A`` at all, so one in the input is almost always a labelling
mistake (0-based labels, a swapped pair) that should not pass silently.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from fractions import Fraction
from numbers import Integral
from typing import Any

import numpy as np
import scipy.sparse as sps
import sympy as sp

from cpfkit._arrays import readonly
from cpfkit._validate import shown
from cpfkit.errors import GraphError
from cpfkit.graph.entries import label, matrix_entries, show_entry, weight_values
from cpfkit.limits import MAX_VEHICLES, REPR_EDGES

__all__ = ["Digraph", "laplacian_from_weighted_edges"]

#: Relative tolerance on the row sums of a floating-point Laplacian.
ROW_SUM_RTOL = 1e-12


def laplacian_from_weighted_edges(n: int, edges: Iterable[tuple[int, int]],
                                  weights: Iterable[Any]) -> sp.Matrix:
    """Exact Laplacian ``L = D - A`` (out-degree ``D``) of weighted 1-based edges.

    The weights may be numbers or sympy symbols, so the result also serves
    the symbolic proof of (16) = (18).

    Examples
    --------
    >>> laplacian_from_weighted_edges(2, [(1, 2)], [sp.Symbol("w")])
    Matrix([
    [w, -w],
    [0,  0]])
    """
    L = sp.zeros(n, n)
    for (i, j), w in zip(edges, weights, strict=True):
        L[i - 1, j - 1] -= w
        L[i - 1, i - 1] += w
    return L


@dataclass(frozen=True, eq=False)
class Digraph:
    """A weighted communication digraph on vehicles 1..n.

    Parameters
    ----------
    n : int
        Number of vehicles, ``n >= 1``.
    edges : array_like of int, shape (m, 2)
        1-based pairs ``[i, j]``: vehicle i receives from vehicle j.
    weights : array_like of float, shape (m,)
        Positive finite weights ``A[i-1, j-1]``.
    exact_weights : tuple of Fraction, optional
        The weights as exact rationals when the input was exact (integers,
        decimals, fractions). ``None`` means the float weights are exact
        binary rationals.

    Attributes
    ----------
    edges, weights : numpy.ndarray
        Read-only, sorted by ``(i, j)``.

    Raises
    ------
    GraphError
        Empty graph, labels out of range, self-loops, duplicate edges, weights
        that are not finite and positive.

    Examples
    --------
    >>> g = Digraph.from_edges([[1, 2], [2, 3], [3, 1]])
    >>> g.laplacian().tolist()
    [[1.0, -1.0, 0.0], [0.0, 1.0, -1.0], [-1.0, 0.0, 1.0]]
    >>> Digraph.from_edges([[1, 2], [2, 5]], n=4)
    Traceback (most recent call last):
    ...
    cpfkit.errors.GraphError: graph.edges[1] label 5 out of range 1..4, got [2, 5]
    """

    n: int
    edges: np.ndarray
    weights: np.ndarray
    exact_weights: tuple[Fraction, ...] | None = None

    def __post_init__(self) -> None:
        n = self.n
        if isinstance(n, bool) or not isinstance(n, Integral):
            raise GraphError(f"graph.n must be an integer, got {shown(n)}")
        if n < 1:
            raise GraphError(f"graph must have at least one vehicle (empty graph), "
                             f"got n = {shown(n)}")
        if n > MAX_VEHICLES:
            raise GraphError(f"graph must have at most {MAX_VEHICLES} vehicles "
                             f"(limits.MAX_VEHICLES), got n = {shown(n)}")
        edges = np.asarray(self.edges)
        if edges.size == 0:
            edges = np.zeros((0, 2), dtype=np.int64)
        if edges.ndim != 2 or edges.shape[1] != 2 or not np.issubdtype(edges.dtype, np.integer):
            raise GraphError(f"graph.edges must be integer pairs of shape (m, 2), "
                             f"got dtype {edges.dtype} and shape {edges.shape}")
        edges = edges.astype(np.int64)
        m = edges.shape[0]
        bad = np.flatnonzero(((edges < 1) | (edges > n)).any(axis=1))
        if bad.size:
            k = int(bad[0])
            pair = edges[k].tolist()
            label = pair[0] if not 1 <= pair[0] <= n else pair[1]
            raise GraphError(f"graph.edges[{k}] label {label} out of range 1..{n}, got {pair}")
        loops = np.flatnonzero(edges[:, 0] == edges[:, 1])
        if loops.size:
            k = int(loops[0])
            raise GraphError(f"graph.edges[{k}] is a self-loop {edges[k].tolist()}: rejected "
                             "(a vehicle does not receive from itself; self-loops carry no "
                             "information)")
        keys = (edges[:, 0] - 1) * n + (edges[:, 1] - 1)
        order = np.argsort(keys, kind="stable")
        same = keys[order][1:] == keys[order][:-1]
        if same.any():
            later = int(order[1:][same].min())
            first = int(np.flatnonzero(keys == keys[later])[0])
            raise GraphError(f"graph.edges[{later}] duplicates graph.edges[{first}]: "
                             f"{edges[later].tolist()}")
        weights = np.asarray(self.weights, dtype=np.float64).reshape(-1)
        if weights.shape != (m,):
            raise GraphError(f"graph.weights must have one entry per edge ({m}), "
                             f"got shape {np.shape(self.weights)}")
        bad = np.flatnonzero(~(np.isfinite(weights) & (weights > 0)))
        if bad.size:
            k = int(bad[0])
            exact = self.exact_weights
            given = exact[k] if exact and k < len(exact) else weights[k]
            raise GraphError(f"graph.weights[{k}] of edge {edges[k].tolist()} must be finite "
                             f"and > 0 (negative weights are rejected), got {shown(given)}")
        degree = np.bincount(edges[:, 0] - 1, weights=weights, minlength=n)
        if not np.all(np.isfinite(degree)):
            v = int(np.flatnonzero(~np.isfinite(degree))[0])
            raise GraphError(f"graph out-degree of vehicle {v + 1} (the sum of its edge weights) "
                             "overflows float64")
        exact = self.exact_weights
        if exact is not None:
            exact = tuple(exact)
            if len(exact) != m or any(not isinstance(w, Fraction) or w <= 0 for w in exact):
                raise GraphError("graph.exact_weights must be one positive Fraction per edge")
            exact = tuple(exact[k] for k in order)
        object.__setattr__(self, "n", int(n))
        object.__setattr__(self, "edges", readonly(edges[order]))
        object.__setattr__(self, "weights", readonly(weights[order]))
        object.__setattr__(self, "exact_weights", exact)

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_edges(cls, edges: Iterable[Sequence[Any]] | np.ndarray, n: int | None = None,
                   weights: Iterable[Any] | None = None) -> Digraph:
        """Build a digraph from 1-based ``[i, j]`` pairs or ``[i, j, w]`` triples.

        Parameters
        ----------
        edges : iterable
            ``[i, j]`` (vehicle i receives from j, weight 1) or ``[i, j, w]``;
            the two may be mixed.
        n : int, optional
            Number of vehicles (default: the largest label), so isolated
            vehicles can be declared.
        weights : iterable of numbers, optional
            One weight per pair; not allowed together with triples.

        Examples
        --------
        >>> Digraph.from_edges([[1, 2, "1/2"]]).exact_weights
        (Fraction(1, 2),)
        >>> Digraph.from_edges([[1, 1]])
        Traceback (most recent call last):
        ...
        cpfkit.errors.GraphError: graph.edges[0] is a self-loop [1, 1]: rejected (a vehicle \
does not receive from itself; self-loops carry no information)
        """
        if isinstance(edges, np.ndarray) and np.issubdtype(edges.dtype, np.integer) \
                and edges.ndim == 2 and edges.shape[1] == 2:
            pairs = edges.astype(np.int64)
            raw_weights: list[Any] | None = None if weights is None else list(weights)
        else:
            items = list(edges)
            pairs_list: list[tuple[int, int]] = []
            triples: list[Any] = []
            weighted = any(not isinstance(item, str | bytes) and isinstance(item, Sequence)
                           and len(item) == 3 for item in items)
            for k, item in enumerate(items):
                name = f"graph.edges[{k}]"
                if isinstance(item, str | bytes) or not isinstance(item, Sequence | np.ndarray) \
                        or len(item) not in (2, 3):
                    raise GraphError(f"{name} must be a pair [i, j] or a triple [i, j, w], "
                                     f"got {item!r}")
                pairs_list.append((label(name, item[0]), label(name, item[1])))
                if weighted:
                    triples.append(item[2] if len(item) == 3 else 1)
            if triples and weights is not None:
                raise GraphError("graph weights given twice: in the edge triples and in weights")
            raw_weights = triples or (None if weights is None else list(weights))
            pairs = np.array(pairs_list, dtype=np.int64).reshape(-1, 2)
        if pairs.shape[0] == 0 and n is None:
            raise GraphError("graph.edges is empty and n is not given: empty graph")
        if n is None:
            low = int(pairs.min())
            if low < 1:
                k = int(np.flatnonzero((pairs < 1).any(axis=1))[0])
                raise GraphError(f"graph.edges[{k}] label {low} out of range 1..n "
                                 f"(labels start at 1), got {pairs[k].tolist()}")
            n = int(pairs.max())
        m = pairs.shape[0]
        if raw_weights is None:
            return cls(n, pairs, np.ones(m), tuple(Fraction(1) for _ in range(m)))
        if len(raw_weights) != m:
            raise GraphError(f"graph.weights must have one entry per edge ({m}), "
                             f"got {len(raw_weights)}")
        return cls(n, pairs, *weight_values(raw_weights, pairs))

    @classmethod
    def from_adjacency(cls, matrix: Any) -> Digraph:
        """Build a digraph from an adjacency matrix, ``A[i-1, j-1] = w`` for edge ``[i, j]``.

        Entries must be finite and >= 0; the diagonal must be 0 (self-loops
        are rejected).

        Examples
        --------
        >>> Digraph.from_adjacency([[0, 1], [0, 0]]).edges.tolist()
        [[1, 2]]
        >>> Digraph.from_adjacency([[0, -1], [0, 0]])
        Traceback (most recent call last):
        ...
        cpfkit.errors.GraphError: graph.adjacency entry (1, 2) must be >= 0 (negative weights \
are rejected), got -1
        """
        values, exact = matrix_entries("graph.adjacency", matrix)
        n = values.shape[0]
        neg = np.argwhere(values < 0)
        if neg.size:
            r, c = (int(x) for x in neg[0])
            raise GraphError(f"graph.adjacency entry ({r + 1}, {c + 1}) must be >= 0 (negative "
                             f"weights are rejected), got {show_entry(values, exact, r, c)}")
        diag = np.flatnonzero(np.diag(values) != 0)
        if diag.size:
            r = int(diag[0])
            raise GraphError(f"graph.adjacency entry ({r + 1}, {r + 1}) is a self-loop, got "
                             f"{show_entry(values, exact, r, r)}: rejected (self-loops carry no "
                             "information)")
        return cls._from_offdiagonal(n, values, exact, sign=1)

    @classmethod
    def from_laplacian(cls, matrix: Any) -> Digraph:
        """Build a digraph from a Laplacian ``L = D - A``.

        Off-diagonal entries must be <= 0 (they are minus the edge weights) and
        every row must sum to 0: exactly for exact entries (integers,
        decimals, fractions), to ``1e-12`` of the row's absolute sum for
        floats. The diagonal is then taken as minus the sum of its row.

        Examples
        --------
        >>> Digraph.from_laplacian([[1, -1, 0], [0, 1, -1], [-1, 0, 1]]).edges.tolist()
        [[1, 2], [2, 3], [3, 1]]
        >>> Digraph.from_laplacian([[1, -1], [0, 1]])
        Traceback (most recent call last):
        ...
        cpfkit.errors.GraphError: graph.laplacian row 2 must sum to 0 (L = D - A), got 1
        """
        values, exact = matrix_entries("graph.laplacian", matrix)
        n = values.shape[0]
        off = values.copy()
        np.fill_diagonal(off, 0.0)
        pos = np.argwhere(off > 0)
        if pos.size:
            r, c = (int(x) for x in pos[0])
            raise GraphError(f"graph.laplacian entry ({r + 1}, {c + 1}) must be <= 0 (minus the "
                             f"weight of edge [{r + 1}, {c + 1}]), "
                             f"got {show_entry(values, exact, r, c)}")
        for r in range(n):
            if exact is not None:
                total: Any = sum(exact[r], Fraction(0))
                bad = total != 0
            else:
                total = float(np.sum(values[r]))
                bad = abs(total) > ROW_SUM_RTOL * float(np.sum(np.abs(values[r])))
            if bad:
                shown = str(total) if exact is not None else repr(total)
                raise GraphError(f"graph.laplacian row {r + 1} must sum to 0 (L = D - A), "
                                 f"got {shown}")
        return cls._from_offdiagonal(n, values, exact, sign=-1)

    @classmethod
    def _from_offdiagonal(cls, n: int, values: np.ndarray, exact: list[list[Fraction]] | None,
                          sign: int) -> Digraph:
        off = values * sign
        np.fill_diagonal(off, 0.0)
        rows, cols = np.nonzero(off)
        pairs = np.column_stack([rows + 1, cols + 1]).astype(np.int64)
        if exact is None:
            return cls(n, pairs, off[rows, cols])
        ws = tuple(exact[r][c] * sign for r, c in zip(rows.tolist(), cols.tolist(), strict=True))
        return cls(n, pairs, np.array([float(w) for w in ws]), ws)

    @classmethod
    def from_networkx(cls, graph: Any, weight: str = "weight") -> Digraph:
        """Build a digraph from a networkx ``DiGraph`` with nodes ``1..n``.

        A networkx edge ``i -> j`` means "i listens to j" (i receives from j),
        so :meth:`laplacian` equals ``nx.laplacian_matrix(G)`` (out-degree) in
        node order 1..n. The edge attribute ``weight`` (default 1) is the weight.

        Examples
        --------
        >>> import networkx as nx
        >>> Digraph.from_networkx(nx.DiGraph([(1, 2), (2, 1)])).edges.tolist()
        [[1, 2], [2, 1]]
        """
        nx = _networkx()

        if not isinstance(graph, nx.DiGraph) or graph.is_multigraph():
            raise GraphError(f"graph must be a networkx DiGraph (directed, no multi-edges), got "
                             f"{type(graph).__name__}; use G.to_directed() for an undirected one")
        nodes = list(graph.nodes)
        if not nodes:
            raise GraphError("graph (networkx) has no nodes: empty graph")
        n = len(nodes)
        if any(isinstance(v, bool) or not isinstance(v, Integral) for v in nodes) \
                or set(nodes) != set(range(1, n + 1)):
            raise GraphError(f"graph (networkx) nodes must be the vehicle labels 1..{n}, "
                             f"got {sorted(nodes, key=repr)[:10]!r}")
        edges = [(i, j) for i, j in graph.edges]
        weights = [graph.edges[i, j].get(weight, 1) for i, j in edges]
        return cls.from_edges(edges, n=n, weights=weights)

    # ------------------------------------------------------------------ views
    @property
    def m(self) -> int:
        """Number of edges."""
        return int(self.edges.shape[0])

    def exact_weight_values(self) -> tuple[Fraction, ...]:
        """The weights as exact rationals (the stored binary value for float input)."""
        if self.exact_weights is not None:
            return self.exact_weights
        return tuple(Fraction(float(w)) for w in self.weights)

    def adjacency(self, sparse: bool = False) -> np.ndarray | sps.csr_array:
        """Adjacency ``A`` (``A[i-1, j-1] = w`` for edge ``[i, j]``), dense read-only or CSR."""
        rows, cols = self.edges[:, 0] - 1, self.edges[:, 1] - 1
        if sparse:  # edges are sorted by (i, j): this is canonical CSR already
            indptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=self.n))])
            return sps.csr_array((self.weights, cols, indptr), shape=(self.n, self.n))
        A = np.zeros((self.n, self.n))
        A[rows, cols] = self.weights
        return readonly(A, copy=False)

    def out_degree(self) -> np.ndarray:
        """Weighted out-degrees ``|J_i|`` (the diagonal of ``D``), read-only."""
        return readonly(np.bincount(self.edges[:, 0] - 1, weights=self.weights,
                                    minlength=self.n), np.float64, copy=False)

    def laplacian(self, sparse: bool = False) -> np.ndarray | sps.csr_array:
        """``L = D - A`` with the out-degree ``D`` (Section III-A), dense read-only or CSR."""
        if sparse:
            L = sps.diags_array(self.out_degree()).tocsr() - self.adjacency(sparse=True)
            return L.tocsr()
        L = -np.array(self.adjacency())
        L[np.arange(self.n), np.arange(self.n)] = self.out_degree()
        return readonly(L + 0.0, copy=False)

    def laplacian_exact(self) -> sp.Matrix:
        """``L = D - A`` as a sympy matrix of exact rationals."""
        return laplacian_from_weighted_edges(
            self.n, [(int(i), int(j)) for i, j in self.edges],
            [sp.Rational(w.numerator, w.denominator) for w in self.exact_weight_values()])

    def edge_list(self) -> list[tuple[int, int]]:
        """The edges as 1-based ``(i, j)`` tuples, sorted."""
        return [(int(i), int(j)) for i, j in self.edges]

    def relabel(self, permutation: Sequence[int]) -> Digraph:
        """Return the digraph with vehicle ``v`` renamed ``permutation[v - 1]`` (1-based).

        Examples
        --------
        >>> Digraph.from_edges([[1, 2]]).relabel([2, 1]).edges.tolist()
        [[2, 1]]
        """
        perm = np.asarray(permutation)
        if perm.shape != (self.n,) or sorted(perm.tolist()) != list(range(1, self.n + 1)):
            raise GraphError(f"permutation must be a permutation of 1..{self.n}, "
                             f"got {list(permutation)!r}")
        return Digraph(self.n, perm[self.edges - 1], self.weights, self.exact_weights)

    def without_edge(self, index: int) -> Digraph:
        """Return the digraph with ``edges[index]`` removed (the same ``n``)."""
        if not 0 <= index < self.m:
            raise GraphError(f"edge index must be in 0..{self.m - 1}, got {index}")
        keep = np.arange(self.m) != index
        exact = None if self.exact_weights is None else tuple(
            w for k, w in enumerate(self.exact_weights) if k != index)
        return Digraph(self.n, self.edges[keep], self.weights[keep], exact)

    def to_networkx(self) -> Any:
        """A networkx ``DiGraph``: an edge ``i -> j`` (attribute ``weight``) per edge ``[i, j]``."""
        nx = _networkx()

        G = nx.DiGraph()
        G.add_nodes_from(range(1, self.n + 1))
        G.add_weighted_edges_from((int(i), int(j), float(w))
                                  for (i, j), w in zip(self.edges, self.weights, strict=True))
        return G

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Digraph):
            return NotImplemented
        return (self.n == other.n and np.array_equal(self.edges, other.edges)
                and self.exact_weight_values() == other.exact_weight_values())

    def __hash__(self) -> int:
        return hash((self.n, self.edges.tobytes(), self.exact_weight_values()))

    def __repr__(self) -> str:
        shown = self.edge_list()[:REPR_EDGES]
        more = ", ..." if self.m > REPR_EDGES else ""
        body = ", ".join(f"[{i}, {j}]" for i, j in shown)
        return f"Digraph(n={self.n}, edges=[{body}{more}])"


def _networkx() -> Any:
    """Import networkx, an optional dependency (``pip install cpfkit[networkx]``)."""
    try:
        import networkx
    except ModuleNotFoundError:
        raise ImportError("networkx is needed to convert a Digraph from or to networkx; "
                          "install it with: pip install 'cpfkit[networkx]'") from None
    return networkx
