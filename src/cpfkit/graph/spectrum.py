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

Only the non-trivial blocks are handed to LAPACK (``eigvalsh`` when the block
is symmetric, so undirected parts have exactly real spectra, ``eigvals``
otherwise). No dense n x n matrix is formed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse.csgraph import connected_components

from cpfkit._arrays import readonly
from cpfkit.graph.digraph import Digraph
from cpfkit.graph.reachability import Components, strong_components

__all__ = ["BlockStructure", "LaplacianSpectrum", "block_eigenvalues", "block_matrix",
           "block_structure", "dense_block_spectrum", "l11_eigenvalues", "laplacian_spectrum",
           "sort_eigenvalues"]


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


def block_eigenvalues(block: np.ndarray, zeros: int = 0) -> np.ndarray:
    """Eigenvalues of one diagonal block, with ``zeros`` of them set to an exact 0.

    ``zeros`` is the number of structural zero eigenvalues (1 for a sink
    component); the values of smallest modulus are replaced.
    """
    k = block.shape[0]
    if k == 1:
        values = np.array([block[0, 0]], dtype=np.complex128)
    elif np.array_equal(block, block.T):
        values = np.linalg.eigvalsh(block).astype(np.complex128)
    else:
        values = np.linalg.eigvals(block).astype(np.complex128)
    if zeros:
        values[np.argsort(np.abs(values), kind="stable")[:zeros]] = 0.0
    return values


def dense_block_spectrum(block: np.ndarray, external: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray, int]:
    """Spectrum of a dense diagonal block that may have split into several SCCs.

    Parameters
    ----------
    block : numpy.ndarray, shape (k, k)
        Rows of L restricted to k vertices (full out-degree on the diagonal).
    external : numpy.ndarray of int, shape (k,)
        Number of arcs from each vertex to vertices outside the block.

    Returns
    -------
    values : numpy.ndarray of complex
        The eigenvalues, with one exact 0 per sink sub-component.
    zero : numpy.ndarray of bool
        Which of them are those structural zeros.
    sinks : int
        Number of sub-components that no arc leaves.

    Examples
    --------
    >>> dense_block_spectrum(np.array([[1.0, -1.0], [0.0, 0.0]]), np.array([0, 0]))[2]
    1
    """
    k = block.shape[0]
    arcs = (block != 0) & ~np.eye(k, dtype=bool)
    count, labels = connected_components(arcs, directed=True, connection="strong")
    rows, cols = np.nonzero(arcs)
    has_out = np.zeros(count, dtype=bool)
    has_out[labels[rows[labels[rows] != labels[cols]]]] = True
    has_out[labels[np.asarray(external) > 0]] = True
    values, zero = [], []
    for c in range(count):
        idx = np.flatnonzero(labels == c)
        sink = not has_out[c]
        part = block_eigenvalues(block[np.ix_(idx, idx)], zeros=int(sink))
        mark = np.zeros(part.size, dtype=bool)
        if sink:
            mark[np.flatnonzero(part == 0)[:1]] = True
        values.append(part)
        zero.append(mark)
    return np.concatenate(values), np.concatenate(zero), int(np.count_nonzero(~has_out))


@dataclass(frozen=True)
class LaplacianSpectrum:
    """The spectrum of ``L`` (all arrays read-only).

    Attributes
    ----------
    eigenvalues : numpy.ndarray of complex, shape (n,)
        Sorted by real, then imaginary part; structural zeros are exact 0.
    component : numpy.ndarray of int, shape (n,)
        The SCC whose block contributes each eigenvalue.
    structural_zero : numpy.ndarray of bool, shape (n,)
        The exact zeros, one per sink component.
    structure : BlockStructure
    """

    eigenvalues: np.ndarray
    component: np.ndarray
    structural_zero: np.ndarray
    structure: BlockStructure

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


def laplacian_spectrum(graph: Digraph, structure: BlockStructure | None = None
                       ) -> LaplacianSpectrum:
    """Eigenvalues of ``L`` block by block in SCC order (see the module notes).

    Examples
    --------
    >>> s = laplacian_spectrum(Digraph.from_edges([[2, 1], [3, 2], [3, 1]]))
    >>> s.eigenvalues.real.tolist(), s.structural_zero.tolist()
    ([0.0, 1.0, 2.0], [True, False, False])
    """
    structure = structure or block_structure(graph)
    comps = structure.components
    sizes = structure.sizes()
    values = np.empty(graph.n, dtype=np.complex128)
    owner = np.empty(graph.n, dtype=np.int64)
    zero = np.zeros(graph.n, dtype=bool)
    single = np.flatnonzero(sizes == 1)
    first = structure.starts[single]
    values[first] = structure.degree[structure.vertices[first]]
    owner[first] = single
    zero[first] = comps.sink[single]
    values[first[comps.sink[single]]] = 0.0
    for c in np.flatnonzero(sizes > 1).tolist():
        lo, hi = int(structure.starts[c]), int(structure.starts[c + 1])
        sink = bool(comps.sink[c])
        block_values = block_eigenvalues(block_matrix(graph, structure, c), zeros=int(sink))
        values[lo:hi] = block_values
        owner[lo:hi] = c
        zero[lo:hi] = block_values == 0 if sink else False
        if sink and np.count_nonzero(zero[lo:hi]) != 1:  # keep exactly one structural zero
            hits = np.flatnonzero(zero[lo:hi])
            zero[lo:hi] = False
            zero[lo + hits[0]] = True
    order = np.lexsort((values.imag, values.real))
    return LaplacianSpectrum(readonly(values[order], copy=False),
                             readonly(owner[order], copy=False),
                             readonly(zero[order], copy=False), structure)
