"""The Laplacian spectrum from the block-triangular structure of L in SCC order.

Ordering the vertices by strongly connected component (in a topological order
of the condensation) makes ``L = D - A`` block triangular: vertex i only
receives from its own component or from components downstream. The
eigenvalues of L are therefore those of the diagonal blocks ``L_XX`` (the
rows and columns of component X, with the full out-degree on the diagonal):

* a component of one vertex v contributes exactly ``deg(v)`` (no rounding for
  integer weights), so acyclic parts are exact and cost nothing;
* a sink component (no arc leaves it) is a Laplacian itself and contributes
  exactly one eigenvalue 0, which is set to an exact 0 (Lin's lemma applied to
  the strongly connected block); its other eigenvalues have positive real part;
* a non-sink block is a nonsingular M-matrix: all its eigenvalues have positive
  real part.

The non-trivial blocks go to :mod:`cpfkit.graph.certified`: a symmetric block
has an exactly real spectrum (``eigvalsh``); a block of at most
:data:`~cpfkit.limits.EXACT_BLOCK_MAX` vehicles is decided exactly (its
characteristic polynomial over the rationals, squarefree factorisation and
certified root isolation), so a repeated or defective eigenvalue is exactly
repeated and, when real, exactly real; a larger one gets LAPACK's eigenvalues
with an enclosure disk each. Every eigenvalue therefore carries a radius and
a proven-real flag, and overlapping disks form clusters. No dense n x n
matrix is formed.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np
from scipy.sparse.csgraph import connected_components

from cpfkit._arrays import readonly
from cpfkit.errors import LimitError
from cpfkit.graph.certified import BlockEigenvalues, Factor, block_eigenvalues_certified
from cpfkit.graph.digraph import Digraph
from cpfkit.graph.reachability import Components, strong_components
from cpfkit.limits import EXACT_BLOCK_MAX, LARGE_BLOCK_MIN_VEHICLES

__all__ = ["BlockStructure", "LaplacianSpectrum", "SpectrumCertification", "block_matrix",
           "block_matrix_exact", "block_structure", "dense_block_spectrum", "l11_eigenvalues",
           "laplacian_spectrum", "sort_eigenvalues"]


def sort_eigenvalues(values: np.ndarray) -> np.ndarray:
    """Sort complex values by real part, then imaginary part (a canonical order)."""
    values = np.asarray(values, dtype=np.complex128)
    return values[np.lexsort((values.imag, values.real))]


@dataclass(frozen=True)
class BlockStructure:
    """The SCC block structure of ``L`` (all arrays read-only, 0-based vertices).

    Attributes
    ----------
    components : Components
    vertices : numpy.ndarray
        Vertices grouped by component; component c is
        ``vertices[starts[c]:starts[c + 1]]``.
    starts : numpy.ndarray
    position : numpy.ndarray
        Index of each vertex inside its component's block.
    intra_edges : numpy.ndarray
        Indices into ``graph.edges`` of the arcs inside a component, grouped by
        component; component c is ``intra_edges[intra_starts[c]:intra_starts[c + 1]]``.
    intra_starts : numpy.ndarray
    external_out : numpy.ndarray
        Number of arcs from each vertex to other components.
    degree : numpy.ndarray
        Weighted out-degree of each vertex.
    """

    components: Components
    vertices: np.ndarray
    starts: np.ndarray
    position: np.ndarray
    intra_edges: np.ndarray
    intra_starts: np.ndarray
    external_out: np.ndarray
    degree: np.ndarray

    def sizes(self) -> np.ndarray:
        """Number of vertices of each component."""
        return np.diff(self.starts)

    def members(self, component: int) -> np.ndarray:
        """0-based vertices of ``component``."""
        return self.vertices[self.starts[component]:self.starts[component + 1]]

    def edges_of(self, component: int) -> np.ndarray:
        """Indices of the arcs inside ``component``."""
        return self.intra_edges[self.intra_starts[component]:self.intra_starts[component + 1]]


def block_structure(graph: Digraph) -> BlockStructure:
    """Group the vertices and arcs of ``graph`` by strongly connected component."""
    comps = strong_components(graph)
    labels = comps.labels
    vertices = np.argsort(labels, kind="stable")
    starts = np.concatenate([[0], np.cumsum(np.bincount(labels, minlength=comps.count))])
    position = np.empty(graph.n, dtype=np.int64)
    position[vertices] = np.arange(graph.n) - starts[labels[vertices]]
    tails, heads = graph.edges[:, 0] - 1, graph.edges[:, 1] - 1
    inside = labels[tails] == labels[heads]
    idx = np.flatnonzero(inside)
    idx = idx[np.argsort(labels[tails[idx]], kind="stable")]
    intra_starts = np.concatenate(
        [[0], np.cumsum(np.bincount(labels[tails[idx]], minlength=comps.count))])
    external_out = np.bincount(tails[~inside], minlength=graph.n)
    fresh = (vertices, starts, position, idx, intra_starts, external_out)
    return BlockStructure(comps, *(readonly(x, copy=False) for x in fresh), graph.out_degree())


def block_matrix(graph: Digraph, structure: BlockStructure, component: int,
                 drop_edge: int | None = None) -> np.ndarray:
    """The diagonal block ``L_XX`` of component X (optionally with one arc removed).

    The diagonal holds the full out-degree, including arcs that leave X.
    """
    members = structure.members(component)
    k = members.size
    block = np.zeros((k, k))
    block[np.arange(k), np.arange(k)] = structure.degree[members]
    arcs = structure.edges_of(component)
    if drop_edge is not None:
        arcs = arcs[arcs != drop_edge]
        tail = int(graph.edges[drop_edge, 0]) - 1
        block[structure.position[tail], structure.position[tail]] -= graph.weights[drop_edge]
    rows = structure.position[graph.edges[arcs, 0] - 1]
    cols = structure.position[graph.edges[arcs, 1] - 1]
    np.add.at(block, (rows, cols), -graph.weights[arcs])
    return block


def block_matrix_exact(graph: Digraph, structure: BlockStructure, component: int,
                       drop_edge: int | None = None) -> list[list[Fraction]]:
    """:func:`block_matrix` in exact rationals (the graph's exact weights), as rows of Fractions.

    Examples
    --------
    >>> g = Digraph.from_edges([[1, 2], [2, 1]], weights=["1/3", 1])
    >>> block_matrix_exact(g, block_structure(g), 0)[0]
    [Fraction(1, 3), Fraction(-1, 3)]
    """
    members = structure.members(component)
    k = members.size
    exact = graph.exact_weight_values()
    rows = [[Fraction(0)] * k for _ in range(k)]
    for e in range(graph.m):
        tail = int(graph.edges[e, 0]) - 1
        if e == drop_edge or structure.components.labels[tail] != component:
            continue
        i = int(structure.position[tail])
        rows[i][i] += exact[e]
        head = int(graph.edges[e, 1]) - 1
        if structure.components.labels[head] == component:
            rows[i][int(structure.position[head])] -= exact[e]
    return rows


def dense_block_spectrum(block: np.ndarray, external: np.ndarray,
                         exact_block: list[list[Fraction]] | None = None,
                         exact: bool = True) -> tuple[list[BlockEigenvalues], int]:
    """Certified spectrum of a diagonal block that may have split into several SCCs.

    Parameters
    ----------
    block : numpy.ndarray, shape (k, k)
        Rows of L restricted to k vertices (full out-degree on the diagonal).
    external : numpy.ndarray of int, shape (k,)
        Number of arcs from each vertex to vertices outside the block.
    exact_block : list of list of Fraction, optional
        The same rows exactly (for the exact path of small sub-components).
    exact : bool, optional
        False: enclosures only (see :func:`block_eigenvalues_certified`).

    Returns
    -------
    parts : list of BlockEigenvalues
        One per sub-component, with one exact 0 per sink sub-component.
    sinks : int
        Number of sub-components that no arc leaves.

    Examples
    --------
    >>> dense_block_spectrum(np.array([[1.0, -1.0], [0.0, 0.0]]), np.array([0, 0]))[1]
    1
    """
    k = block.shape[0]
    arcs = (block != 0) & ~np.eye(k, dtype=bool)
    count, labels = connected_components(arcs, directed=True, connection="strong")
    rows, cols = np.nonzero(arcs)
    has_out = np.zeros(count, dtype=bool)
    has_out[labels[rows[labels[rows] != labels[cols]]]] = True
    has_out[labels[np.asarray(external) > 0]] = True
    parts = []
    for c in range(count):
        idx = np.flatnonzero(labels == c)
        sub = None if exact_block is None else [[exact_block[i][j] for j in idx] for i in idx]
        parts.append(block_eigenvalues_certified(block[np.ix_(idx, idx)], not has_out[c], sub,
                                                 exact))
    return parts, int(np.count_nonzero(~has_out))


@dataclass(frozen=True)
class SpectrumCertification:
    """What is proven about a Laplacian spectrum, in the order of its eigenvalues.

    Attributes
    ----------
    radius : numpy.ndarray of float
        Enclosure radius of each eigenvalue.
    real : numpy.ndarray of bool
        Proven real.
    cluster : numpy.ndarray of int
        Eigenvalues whose disks overlap share a label.
    methods : tuple of (str, int)
        How many eigenvalues each method gave (see :mod:`cpfkit.graph.certified`).
    notes : tuple of str
        Why blocks left the exact path.
    large : tuple of (int, str, str)
        For each large block analysed sparsely: its size, its method and what it
        guarantees (:class:`~cpfkit.coordination.large_block.LargeBlockAnalysis`).
    """

    radius: np.ndarray
    real: np.ndarray
    cluster: np.ndarray
    methods: tuple[tuple[str, int], ...]
    notes: tuple[str, ...]
    large: tuple[tuple[int, str, str], ...] = ()

    @property
    def exact(self) -> bool:
        """Whether every eigenvalue comes from an exactly decided block."""
        return all(m != "enclosure" for m, _ in self.methods)

    @property
    def max_radius(self) -> float:
        """The largest finite enclosure radius (0 for none): the eigenvalues of large blocks
        have none (see :attr:`large`)."""
        finite = self.radius[np.isfinite(self.radius)]
        return float(np.max(finite)) if finite.size else 0.0

    @property
    def unresolved(self) -> int:
        """Eigenvalues in clusters of several disks (their values are not certified; the
        eigenvalues of large blocks are counted in :attr:`large`, not here)."""
        counts = np.bincount(self.cluster, minlength=self.cluster.size)
        return int(np.count_nonzero(counts[self.cluster] > 1))


@dataclass(frozen=True)
class LaplacianSpectrum:
    """The spectrum of ``L`` with what is proven about each eigenvalue (arrays read-only).

    Attributes
    ----------
    eigenvalues : numpy.ndarray of complex, shape (n,)
        Sorted by real, then imaginary part; structural zeros are exact 0, and
        eigenvalues proven real have an imaginary part of exactly 0.
    component : numpy.ndarray of int, shape (n,)
        The SCC whose block contributes each eigenvalue.
    structural_zero : numpy.ndarray of bool, shape (n,)
        The exact zeros, one per sink component.
    structure : BlockStructure
    radius : numpy.ndarray of float, shape (n,)
        Each eigenvalue lies within this distance of its value (within the
        union of its cluster's disks when it shares a cluster).
    real : numpy.ndarray of bool, shape (n,)
        Proven real.
    exact : numpy.ndarray of bool, shape (n,)
        From a block decided exactly (one vertex, symmetric, or the exact
        path of :mod:`cpfkit.graph.certified`): condition (17) on it can be
        decided in rational arithmetic.
    cluster : numpy.ndarray of int, shape (n,)
        Eigenvalues whose disks overlap share a label.
    blocks : tuple of (int, BlockEigenvalues)
        The certified spectrum of each component of more than one vertex.
    precise : numpy.ndarray of object, shape (n,)
        Eigenvalues of exactly decided blocks to the isolation's digits (mpmath
        numbers; None elsewhere).
    partial : tuple of (int, int, int)
        ``(component, size, computed)`` for each large block analysed sparsely:
        it contributes ``computed`` eigenvalues, not ``size``, so the arrays
        are shorter than n (they are then not certified: see ``large``).
    large : tuple of (int, LargeBlockAnalysis)
        Those analyses, with their verdicts and guarantees.
    """

    eigenvalues: np.ndarray
    component: np.ndarray
    structural_zero: np.ndarray
    structure: BlockStructure
    radius: np.ndarray
    real: np.ndarray
    exact: np.ndarray
    cluster: np.ndarray
    blocks: tuple[tuple[int, BlockEigenvalues], ...] = ()
    precise: np.ndarray | None = None
    partial: tuple[tuple[int, int, int], ...] = ()
    large: tuple[tuple[int, Any], ...] = ()

    @property
    def components(self) -> Components:
        """The strongly connected components."""
        return self.structure.components

    @property
    def nonzero(self) -> np.ndarray:
        """The eigenvalues other than the structural zeros (the mu != 0 of eq. 17)."""
        return self.eigenvalues[~self.structural_zero]

    @property
    def l11_eigenvalues(self) -> np.ndarray:
        """sigma(L11) of eq. (13): the spectrum of L with one zero removed."""
        return l11_eigenvalues(self.eigenvalues, self.structural_zero)

    @property
    def factors(self) -> tuple[Factor, ...]:
        """The squarefree factors of the exactly decided blocks (their nonzero eigenvalues)."""
        return tuple(f for _, part in self.blocks for f in part.factors)

    @property
    def isolated(self) -> np.ndarray:
        """Whether each eigenvalue's disk holds it alone."""
        counts = np.bincount(self.cluster, minlength=self.cluster.size)
        return counts[self.cluster] == 1

    @property
    def methods(self) -> dict[str, int]:
        """How many eigenvalues each method covers (``single``, ``symmetric``, ``exact``,
        ``enclosure``, and ``sparse``: the vehicles of the large blocks, whose analyses
        compute only the eigenvalues that decide)."""
        out: dict[str, int] = {}
        singles = int(np.count_nonzero(self.structure.sizes() == 1))
        if singles:
            out["single"] = singles
        for _, part in self.blocks:
            out[part.method] = out.get(part.method, 0) + part.values.size
        for _, k, _m in self.partial:
            out["sparse"] = out.get("sparse", 0) + k
        return out

    @property
    def notes(self) -> tuple[str, ...]:
        """Why blocks left the exact path (one note per distinct reason)."""
        return tuple(dict.fromkeys(part.note for _, part in self.blocks if part.note))

    def certification(self) -> SpectrumCertification:
        """What is proven about these eigenvalues, as data for a report."""
        return SpectrumCertification(self.radius, self.real, self.cluster,
                                     tuple(self.methods.items()), self.notes,
                                     tuple((f.size, f.method, f.guarantee)
                                           for _, f in self.large))


def l11_eigenvalues(eigenvalues: np.ndarray, structural_zero: np.ndarray) -> np.ndarray:
    """sigma(L11) of eq. (13): ``eigenvalues`` of L without the first structural zero.

    By (13), ``F^-1 L F = diag(0, L11)``: L11 has the eigenvalues of L but one
    0, which is an exact (structural) zero of a sink component. With several
    sink components the other zeros stay (L11 is then singular).

    Examples
    --------
    >>> l11_eigenvalues(np.array([0.0, 0.0, 2.0]), np.array([True, True, False])).tolist()
    [0.0, 2.0]
    """
    keep = np.ones(eigenvalues.size, dtype=bool)
    keep[np.flatnonzero(structural_zero)[:1]] = False
    return eigenvalues[keep]


def laplacian_spectrum(graph: Digraph, structure: BlockStructure | None = None,
                       large: Mapping[int, Any] | None = None
                       ) -> LaplacianSpectrum:
    """Eigenvalues of ``L`` block by block in SCC order (see the module notes).

    Parameters
    ----------
    graph : Digraph
    structure : BlockStructure, optional
    large : mapping of int to LargeBlockAnalysis, optional
        The sparse analyses (:mod:`cpfkit.coordination.large_block`) of the components
        of at least :data:`~cpfkit.limits.LARGE_BLOCK_MIN_VEHICLES` vehicles,
        by component: such a block contributes the eigenvalues its analysis
        computed (and its structural 0), not all of them, and the spectrum is
        then partial (:attr:`LaplacianSpectrum.partial`).

    Raises
    ------
    LimitError
        A component of at least ``LARGE_BLOCK_MIN_VEHICLES`` vehicles has no
        analysis in ``large``: its dense eigen-decomposition is refused.

    Examples
    --------
    >>> s = laplacian_spectrum(Digraph.from_edges([[2, 1], [3, 2], [3, 1]]))
    >>> s.eigenvalues.real.tolist(), s.structural_zero.tolist()
    ([0.0, 1.0, 2.0], [True, False, False])

    A Jordan chain: on the ring 1 <- 2 <- 3 <- 1 where 3 also hears 2, the
    eigenvalue 2 is double and defective; it is exactly real and double
    (LAPACK alone returns a complex pair 2 +- 1e-8 j).

    >>> s = laplacian_spectrum(Digraph.from_edges([[1, 2], [2, 3], [3, 1], [3, 2]]))
    >>> s.eigenvalues.tolist(), bool(s.real.all()), s.methods
    ([0j, (2+0j), (2+0j)], True, {'exact': 3})
    """
    structure = structure or block_structure(graph)
    comps = structure.components
    sizes = structure.sizes()
    # components of one vertex: their out-degree, exactly (0 for a sink)
    single = np.flatnonzero(sizes == 1)
    first = structure.starts[single]
    one = structure.degree[structure.vertices[first]].astype(np.complex128)
    one[comps.sink[single]] = 0.0
    pieces = {"values": [one], "owner": [single], "zero": [comps.sink[single]],
              "radius": [np.zeros(single.size)], "real": [np.ones(single.size, dtype=bool)],
              "exact": [np.ones(single.size, dtype=bool)],
              "precise": [np.full(single.size, None, dtype=object)],
              "cluster": [np.arange(single.size)]}
    offset = single.size  # clusters: a block's own labels, offset so that blocks share none
    blocks, partial, analyses = [], [], []
    for c in np.flatnonzero(sizes > 1).tolist():
        k = int(sizes[c])
        sink = bool(comps.sink[c])
        if k >= LARGE_BLOCK_MIN_VEHICLES:
            if large is None or c not in large:
                raise LimitError(
                    f"laplacian spectrum: a strongly connected component of {k} vehicles is "
                    f"at least limits.LARGE_BLOCK_MIN_VEHICLES = {LARGE_BLOCK_MIN_VEHICLES}; "
                    "rule: such a block is not diagonalised densely, only analysed sparsely "
                    "for given gains (eigen_report, cpfkit.coordination.large_block)")
            found = large[c]
            mu = np.concatenate([[0.0] if sink else [], found.eigenvalues]).astype(complex)
            m = mu.size
            partial.append((c, k, m))
            analyses.append((c, found))
            zero = np.zeros(m, dtype=bool)
            zero[:int(sink)] = True
            pieces["values"].append(mu)
            pieces["owner"].append(np.full(m, c))
            pieces["zero"].append(zero)
            # a residual is a backward error, not an enclosure: nothing is certified here
            pieces["radius"].append(np.where(zero, 0.0, np.inf))
            pieces["real"].append(zero.copy())
            pieces["exact"].append(np.zeros(m, dtype=bool))
            pieces["precise"].append(np.full(m, None, dtype=object))
            pieces["cluster"].append(offset + np.arange(m))
            offset += m
            continue
        lo, hi = int(structure.starts[c]), int(structure.starts[c + 1])
        exact_block = (block_matrix_exact(graph, structure, c) if hi - lo <= EXACT_BLOCK_MAX
                       else None)
        part = block_eigenvalues_certified(block_matrix(graph, structure, c), sink, exact_block)
        blocks.append((c, part))
        pieces["values"].append(part.values)
        pieces["owner"].append(np.full(k, c))
        pieces["zero"].append(part.zero)
        pieces["radius"].append(part.radius)
        pieces["real"].append(part.real)
        pieces["exact"].append(np.full(k, part.method != "enclosure"))
        pieces["precise"].append(part.precise)
        pieces["cluster"].append(offset + part.cluster)
        offset += k
    cat = {key: np.concatenate(value) for key, value in pieces.items()}
    values = cat["values"]
    order = np.lexsort((values.imag, values.real))
    fresh = (values[order], cat["owner"][order].astype(np.int64), cat["zero"][order].astype(bool))
    tail = (cat["radius"][order], cat["real"][order].astype(bool),
            cat["exact"][order].astype(bool), _first_rank(cat["cluster"][order]))
    precise = cat["precise"][order]
    precise.flags.writeable = False
    return LaplacianSpectrum(*(readonly(x, copy=False) for x in fresh), structure,
                             *(readonly(x, copy=False) for x in tail), tuple(blocks), precise,
                             tuple(partial), tuple(analyses))


def _first_rank(labels: np.ndarray) -> np.ndarray:
    """Cluster labels renamed 0, 1, ... in order of first appearance."""
    _, first, inverse = np.unique(labels, return_index=True, return_inverse=True)
    return np.argsort(np.argsort(first))[inverse].astype(np.int64)
