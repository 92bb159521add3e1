"""Strongly connected components, globally reachable vertices and Lin's lemma (Section III-A).

Arcs run ``i -> j`` for an edge ``[i, j]`` (i receives from j). A vertex is
*globally reachable* when every vertex has a directed path to it. In the
condensation (the DAG of strongly connected components, SCCs) the *sink*
components are those no arc leaves: their vehicles receive from nobody
outside them. A globally reachable vertex exists exactly when there is one
sink component, and the globally reachable vertices are its members.

The components come from :func:`scipy.sparse.csgraph.connected_components`
(``connection="strong"``); the tests check them against networkx's
``attracting_components``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp
from scipy.sparse.csgraph import connected_components
from sympy.polys.matrices import DomainMatrix

from cpfkit._arrays import readonly
from cpfkit.graph.digraph import Digraph

__all__ = [
    "Components",
    "LinLemma",
    "globally_reachable_vertices",
    "has_globally_reachable_vertex",
    "lin_lemma_check",
    "strong_components",
    "zero_eigenvalue_multiplicity",
]


@dataclass(frozen=True)
class Components:
    """The strongly connected components of a digraph.

    Attributes
    ----------
    count : int
        Number of components.
    labels : numpy.ndarray of int, shape (n,)
        ``labels[v]`` is the component of vertex ``v + 1``.
    sink : numpy.ndarray of bool, shape (count,)
        Whether no arc leaves the component.
    """

    count: int
    labels: np.ndarray
    sink: np.ndarray

    @property
    def sink_count(self) -> int:
        """Number of sink components (the multiplicity of the eigenvalue 0 of L)."""
        return int(np.count_nonzero(self.sink))

    def members(self, component: int) -> tuple[int, ...]:
        """The 1-based vertices of ``component``."""
        return tuple(int(v) + 1 for v in np.flatnonzero(self.labels == component))


def strong_components(graph: Digraph) -> Components:
    """Return the SCCs of ``graph`` and which of them are sinks of the condensation.

    Examples
    --------
    >>> c = strong_components(Digraph.from_edges([[1, 2], [2, 1], [3, 1]]))
    >>> c.count, c.sink_count, c.members(int(np.flatnonzero(c.sink)[0]))
    (2, 1, (1, 2))
    """
    count, labels = connected_components(graph.adjacency(sparse=True), directed=True,
                                         connection="strong")
    tails = labels[graph.edges[:, 0] - 1]
    heads = labels[graph.edges[:, 1] - 1]
    sink = np.ones(count, dtype=bool)
    sink[tails[tails != heads]] = False
    return Components(int(count), readonly(labels, np.int64, copy=False),
                      readonly(sink, copy=False))


def globally_reachable_vertices(graph: Digraph,
                                components: Components | None = None) -> tuple[int, ...]:
    """The globally reachable vertices (1-based, ascending); empty when there is none.

    They are the members of the only sink component, when there is one.
    ``components`` are the SCCs of ``graph`` when the caller has them already.

    Examples
    --------
    >>> globally_reachable_vertices(Digraph.from_edges([[1, 2], [2, 3], [3, 1]]))
    (1, 2, 3)
    >>> globally_reachable_vertices(Digraph.from_edges([[2, 1], [3, 1]]))
    (1,)
    >>> globally_reachable_vertices(Digraph.from_edges([[1, 2], [1, 3]]))
    ()
    """
    comps = components if components is not None else strong_components(graph)
    if comps.sink_count != 1:
        return ()
    return comps.members(int(np.flatnonzero(comps.sink)[0]))


def has_globally_reachable_vertex(graph: Digraph) -> bool:
    """Whether some vertex is reachable from every other vertex."""
    return strong_components(graph).sink_count == 1


def zero_eigenvalue_multiplicity(graph: Digraph, exact: bool = False) -> int:
    """``n - rank(L)``: the (geometric) multiplicity of the eigenvalue 0 of ``L``.

    Parameters
    ----------
    graph : Digraph
    exact : bool, optional
        Rank over the rationals (sympy ``DomainMatrix`` over QQ, exact) instead of
        the numerical rank of :func:`numpy.linalg.matrix_rank` (SVD, default
        tolerance). Both need a dense ``L``.

    Notes
    -----
    The eigenvalue 0 of a Laplacian is semisimple, so this is also its
    algebraic multiplicity; the exact test of claim C4 checks it against the
    characteristic polynomial.

    Examples
    --------
    >>> g = Digraph.from_edges([[1, 2], [1, 3]])
    >>> zero_eigenvalue_multiplicity(g), zero_eigenvalue_multiplicity(g, exact=True)
    (2, 2)
    """
    if exact:
        M = DomainMatrix.from_Matrix(graph.laplacian_exact()).convert_to(sp.QQ)
        return graph.n - int(M.rank())
    return graph.n - int(np.linalg.matrix_rank(graph.laplacian()))


@dataclass(frozen=True)
class LinLemma:
    """Lin's lemma checked on one graph: the SCC count against the rank of ``L``.

    Attributes
    ----------
    sink_components : int
        Sink components of the condensation (1 exactly when a globally
        reachable vertex exists).
    multiplicity : int
        ``n - rank(L)``.
    exact : bool
        Whether the rank is exact (rationals) or numerical.
    """

    sink_components: int
    multiplicity: int
    exact: bool

    @property
    def consistent(self) -> bool:
        """Lin's lemma and its converse: 0 is simple exactly when one sink exists.

        The stronger fact ``multiplicity == sink_components`` (the multiplicity
        of 0 counts the sink components) is required too.
        """
        return self.multiplicity == self.sink_components


def lin_lemma_check(graph: Digraph, exact: bool = False) -> LinLemma:
    """Compare the sink components of ``graph`` with ``n - rank(L)``.

    Examples
    --------
    >>> lin_lemma_check(Digraph.from_edges([[1, 2], [2, 3], [3, 1]]), exact=True)
    LinLemma(sink_components=1, multiplicity=1, exact=True)
    """
    return LinLemma(strong_components(graph).sink_count,
                    zero_eigenvalue_multiplicity(graph, exact=exact), exact)
