"""Shared hypothesis strategies for communication digraphs and coordination gains.

Imported by the tests as ``from tests._strategies import ...`` (``tests`` is a
package; this works with ``--import-mode=importlib`` and rootdir the project).
"""

from __future__ import annotations

from hypothesis import strategies as st

from cpfkit.graph.digraph import Digraph

__all__ = ["digraphs", "float_digraphs", "gains", "reachable_digraphs", "relabelled"]

GAIN = st.floats(min_value=0.05, max_value=20.0, allow_nan=False, allow_infinity=False)


def gains() -> st.SearchStrategy[tuple[float, float]]:
    """Coordination gains (a, b), both in [0.05, 20]."""
    return st.tuples(GAIN, GAIN)


@st.composite
def digraphs(draw: st.DrawFn, min_n: int = 1, max_n: int = 7,
             max_weight: int = 4) -> Digraph:
    """A digraph on 1..n with any set of edges (no self-loops) and integer weights."""
    n = draw(st.integers(min_n, max_n))
    pairs = [(i, j) for i in range(1, n + 1) for j in range(1, n + 1) if i != j]
    chosen = draw(st.lists(st.sampled_from(pairs), unique=True)) if pairs else []
    weights = draw(st.lists(st.integers(1, max_weight), min_size=len(chosen),
                            max_size=len(chosen)))
    return Digraph.from_edges(chosen, n=n, weights=weights)


@st.composite
def float_digraphs(draw: st.DrawFn, min_n: int = 1, max_n: int = 7) -> Digraph:
    """A digraph with float weights in [0.01, 100]."""
    g = draw(digraphs(min_n, max_n))
    weights = draw(st.lists(st.floats(0.01, 100.0), min_size=g.m, max_size=g.m))
    return Digraph(g.n, g.edges, weights)


@st.composite
def reachable_digraphs(draw: st.DrawFn, min_n: int = 1, max_n: int = 7,
                       max_weight: int = 4) -> Digraph:
    """A digraph with a globally reachable vertex: a random in-tree to a root plus extra edges."""
    n = draw(st.integers(min_n, max_n))
    order = draw(st.permutations(range(1, n + 1)))
    edges = set()
    for k in range(1, n):  # order[k] listens to an earlier vertex: a path to order[0]
        parent = order[draw(st.integers(0, k - 1))]
        edges.add((order[k], parent))
    pairs = [(i, j) for i in range(1, n + 1) for j in range(1, n + 1) if i != j]
    if pairs:
        edges |= set(draw(st.lists(st.sampled_from(pairs), unique=True, max_size=2 * n)))
    chosen = sorted(edges)
    weights = draw(st.lists(st.integers(1, max_weight), min_size=len(chosen),
                            max_size=len(chosen)))
    return Digraph.from_edges(chosen, n=n, weights=weights)


@st.composite
def relabelled(draw: st.DrawFn, graphs: st.SearchStrategy[Digraph]
               ) -> tuple[Digraph, list[int]]:
    """A digraph and a permutation of its labels (new label of v is perm[v - 1])."""
    g = draw(graphs)
    perm = list(draw(st.permutations(range(1, g.n + 1))))
    return g, perm
