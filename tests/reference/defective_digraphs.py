"""A catalogue of digraphs with repeated and defective Laplacian eigenvalues (issue 23).

Each :class:`Entry` is a communication graph of 3 to 12 vehicles in the
package's convention (an edge ``(i, j)`` or ``(i, j, "w")`` means vehicle i
receives xi_j from vehicle j, with weight w, 1 when omitted), a one-line
reason for being here and the set of *kinds* it exhibits. The kinds are
defined by :func:`tests._exact_eigen_reference.classify`; the tests recompute
them exactly for every entry, so a declared kind is a checked fact.

How the defective blocks were found
-----------------------------------
Jordan chains in a strongly connected block are not rare, but they cannot be
seen in floating point, so they were found by :func:`search`: random strongly
connected digraphs with weights drawn from a small palette, a block matrix
``L_XX + diag(e)`` (``e`` the weights of links leaving the block, for a
non-sink block), a floating-point screen for close eigenvalues, then the exact
test: a factor of multiplicity m of the characteristic polynomial whose
nullities of ``p(B)^k`` show a Jordan block of size 2 or more (rational
arithmetic only). An entry with ``found = k`` is a result of
``search(**SEARCH_RUNS[k])``; a non-sink block is completed by a leader
``n + 1`` (or a sink component) that its vehicles hear with the weights ``e``.
The other entries are built by hand: controls, identical components, several
sinks, undirected parts, and copies of the found blocks.

``python tests/reference/defective_digraphs.py K`` reruns ``SEARCH_RUNS[K]``
and prints its findings, one JSON object a line.
"""

from __future__ import annotations

import json
import random
import sys
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any

__all__ = ["CATALOGUE", "SEARCH_RUNS", "Entry", "search"]


@dataclass(frozen=True)
class Entry:
    """One catalogue graph.

    Attributes
    ----------
    name : str
    n : int
        Number of vehicles.
    description : str
        Why it is in the catalogue.
    edges : tuple of tuple
        ``(i, j)`` or ``(i, j, "w")``, 1-based, w an exact rational as text.
    kinds : frozenset of str
        What it exhibits (see ``classify``), checked by the tests.
    found : int or None
        The key of :data:`SEARCH_RUNS` whose search found its block.
    """

    name: str
    n: int
    description: str
    edges: tuple[tuple[Any, ...], ...]
    kinds: frozenset[str] = field(default_factory=frozenset)
    found: int | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "kinds", frozenset(self.kinds))

    def edge_list(self) -> list[list[Any]]:
        """The edges as lists, the form ``Digraph.from_edges`` takes."""
        return [list(e) for e in self.edges]


#: The searches that found the defective blocks of the catalogue.
SEARCH_RUNS: dict[int, dict[str, Any]] = {
    1: {"seed": 1, "trials": 20000, "sizes": (4, 5, 6), "palette": ("1",), "external": False},
    2: {"seed": 2, "trials": 15000, "sizes": (4, 5, 6, 7), "palette": ("1",), "external": True},
    3: {"seed": 3, "trials": 15000, "sizes": (3, 4, 5, 6), "palette": ("1", "2", "3"),
        "external": False},
    4: {"seed": 4, "trials": 15000, "sizes": (3, 4, 5, 6), "palette": ("1", "1/2", "3/2", "2"),
        "external": False},
    5: {"seed": 5, "trials": 15000, "sizes": (3, 4, 5, 6), "palette": ("1", "1/2", "3/2"),
        "external": True},
    6: {"seed": 6, "trials": 6000, "sizes": (7, 8), "palette": ("1",), "external": False},
    7: {"seed": 7, "trials": 10000, "sizes": (4, 5, 6), "palette": ("1", "2", "3"),
        "external": True},
    8: {"seed": 8, "trials": 20000, "sizes": (5, 6), "palette": ("1",), "external": True},
}


def search(seed: int, trials: int, sizes: tuple[int, ...], palette: tuple[str, ...],
           external: bool) -> list[dict[str, Any]]:
    """Random strongly connected blocks whose matrix is not diagonalisable, decided exactly.

    Parameters
    ----------
    seed : int
        Seed of ``random.Random``.
    trials : int
        Number of random digraphs drawn.
    sizes : tuple of int
        Numbers of vehicles to draw from.
    palette : tuple of str
        Weights to draw from (exact rationals as text).
    external : bool
        Add weights of links leaving the block (a non-sink block).

    Returns
    -------
    list of dict
        One per distinct (size, factorisation, Jordan structure): ``n``,
        ``arcs`` (``[i, j, "w"]``), ``ext`` (vertex -> weight leaving the block),
        ``factors`` and ``defective`` (the Jordan block sizes of each defective factor).
    """
    import numpy as np

    from tests import _exact_eigen_reference as reference

    weights = [Fraction(w) for w in palette]
    rng = random.Random(seed)
    found: dict[Any, dict[str, Any]] = {}
    for _ in range(trials):
        n = rng.choice(sizes)
        p = rng.choice((0.3, 0.4, 0.5))
        arcs = [(i, j, rng.choice(weights)) for i in range(1, n + 1) for j in range(1, n + 1)
                if i != j and rng.random() < p]
        if not arcs:
            continue
        graph = reference.Graph.from_edges(arcs, n=n)
        if not all(all(row) for row in reference.reachability(graph)):
            continue
        ext: dict[int, Fraction] = {}
        if external:
            ext = {i: rng.choice(weights) for i in range(1, n + 1) if rng.random() < 0.35}
            if not ext:
                continue
        block = graph.laplacian()
        for i, w in ext.items():
            block[i - 1][i - 1] += w
        values = np.linalg.eigvals(np.array([[float(x) for x in row] for row in block]))
        gap = np.abs(values[:, None] - values[None, :]) + 9 * np.eye(n)
        if gap.min() > 1e-3:  # a screen only: the exact test below decides
            continue
        factors = reference.factorised_charpoly(block)
        defective = {f: s for f, m in factors if m > 1
                     for s in [reference.jordan_sizes(block, f, m)] if max(s) > 1}
        if not defective:
            continue
        key = (n, tuple(factors), tuple(sorted(defective.items())))
        if key not in found:
            found[key] = {"n": n, "arcs": [[i, j, str(w)] for i, j, w in arcs],
                          "ext": {i: str(w) for i, w in ext.items()},
                          "factors": [[list(f), m] for f, m in factors],
                          "defective": {str(list(f)): list(s) for f, s in defective.items()}}
    return list(found.values())


CATALOGUE: tuple[Entry, ...] = (
    Entry("paper-eq21", 3,
          "the paper's example: L of eq. (21) is the directed 3-cycle (1 hears 2, 2 hears 3, 3 "
          "hears 1)",
          ((1, 2), (2, 3), (3, 1)),
          {"complex", "rational-rhs", "simple-spectrum"}),
    Entry("directed-cycle-4", 4,
          "directed 4-cycle: a simple real eigenvalue 2 inside a non-symmetric block, and 1 +- "
          "i",
          ((1, 2), (2, 3), (3, 4), (4, 1)),
          {"complex", "rational-rhs", "simple-spectrum"}),
    Entry("directed-cycle-5", 5,
          "directed 5-cycle: simple complex pairs, nothing repeated",
          ((1, 2), (2, 3), (3, 4), (4, 5), (5, 1)),
          {"complex", "simple-spectrum"}),
    Entry("weighted-cycle-3", 3,
          "the 3-cycle with weights 1, 2, 3/2: a simple complex pair with rational weights",
          ((1, 2), (2, 3, "2"), (3, 1, "3/2")),
          {"complex", "rational-rhs", "simple-spectrum", "weighted-rational"}),
    Entry("asymmetric-pair-weights", 3,
          "a two-way pair with unequal weights 1 and 2 (not undirected) and a follower",
          ((1, 2), (2, 1, "2"), (3, 1)),
          {"simple-spectrum", "weighted-integer"}),
    Entry("leader-star-4", 4,
          "three followers of one leader: eigenvalue 1 three times, in one-vertex blocks",
          ((2, 1), (3, 1), (4, 1)),
          {"repeated-real"}),
    Entry("leader-chain-5", 5,
          "a chain, each vehicle hears the next: eigenvalue 1 four times, one Jordan chain "
          "through four one-vertex blocks",
          ((1, 2), (2, 3), (3, 4), (4, 5)),
          {"coupled-jordan", "repeated-real"}),
    Entry("undirected-path-4", 4,
          "undirected path: a symmetric block with simple real eigenvalues",
          ((1, 2), (2, 1), (2, 3), (3, 2), (3, 4), (4, 3)),
          {"simple-spectrum", "undirected-part"}),
    Entry("undirected-complete-4", 4,
          "undirected complete graph: eigenvalue 4 three times in a symmetric, diagonalisable "
          "block",
          ((1, 2), (1, 3), (1, 4), (2, 1), (2, 3), (2, 4), (3, 1), (3, 2), (3, 4), (4, 1), (4, 2),
           (4, 3)),
          {"repeated-real", "undirected-part"}),
    Entry("undirected-weighted-path-4", 4,
          "undirected path with weights 1/2, 3/2, 2: symmetric block, rational weights",
          ((1, 2, "1/2"), (2, 1, "1/2"), (2, 3, "3/2"), (3, 2, "3/2"), (3, 4, "2"), (4, 3, "2")),
          {"simple-spectrum", "undirected-part", "weighted-rational"}),
    Entry("bidirectional-ring-10", 10,
          "undirected ring of 10: real eigenvalues in pairs inside one symmetric block",
          ((1, 2), (1, 10), (2, 1), (2, 3), (3, 2), (3, 4), (4, 3), (4, 5), (5, 4), (5, 6),
           (6, 5), (6, 7), (7, 6), (7, 8), (8, 7), (8, 9), (9, 8), (9, 10), (10, 1), (10, 9)),
          {"large", "repeated-real", "undirected-part"}),
    Entry("directed-ring-12", 12,
          "directed ring of 12: twelve simple eigenvalues on a circle, a larger control",
          ((1, 2), (2, 3), (3, 4), (4, 5), (5, 6), (6, 7), (7, 8), (8, 9), (9, 10), (10, 11),
           (11, 12), (12, 1)),
          {"complex", "large", "simple-spectrum"}),
    Entry("jordan2-sink-3", 3,
          "the smallest defective block found: 3 vehicles, 4 links, eigenvalue 2 with one "
          "Jordan block of size 2",
          ((1, 2), (1, 3), (2, 1), (3, 2)),
          {"defective-block", "defective-sink", "repeated-real"},
          found=3),
    Entry("jordan2-sink-4", 4,
          "strongly connected, 4 vehicles: eigenvalue 2 defective (Jordan 2) beside a simple 1",
          ((1, 2), (2, 1), (2, 3), (3, 4), (4, 2)),
          {"defective-block", "defective-sink", "repeated-real"},
          found=1),
    Entry("jordan3-sink-4", 4,
          "strongly connected, 4 vehicles: eigenvalue 2 of multiplicity 3 in a single Jordan "
          "block of size 3",
          ((1, 4), (2, 3), (2, 4), (3, 1), (3, 4), (4, 2)),
          {"defective-block", "defective-sink", "jordan-3", "repeated-real"},
          found=1),
    Entry("jordan21-sink-4", 4,
          "eigenvalue 2 of multiplicity 3 with Jordan blocks 2 + 1 (defective, but not one "
          "chain)",
          ((1, 4), (2, 3), (3, 1), (3, 4), (4, 2), (4, 3)),
          {"defective-block", "defective-sink", "repeated-real"},
          found=1),
    Entry("jordan3-sink-4-dense", 4,
          "9 links on 4 vehicles: eigenvalue 3 in a single Jordan block of size 3",
          ((1, 2), (1, 3), (1, 4), (2, 3), (2, 4), (3, 1), (3, 4), (4, 1), (4, 2)),
          {"defective-block", "defective-sink", "jordan-3", "repeated-real"},
          found=1),
    Entry("jordan4-sink-5", 5,
          "strongly connected, 5 vehicles: eigenvalue 2 in a single Jordan block of size 4",
          ((1, 3), (1, 4), (2, 1), (2, 3), (3, 2), (4, 5), (5, 2), (5, 3)),
          {"defective-block", "defective-sink", "jordan-3", "repeated-real"},
          found=1),
    Entry("jordan22-sink-5", 5,
          "eigenvalue 3 of multiplicity 4 with two Jordan blocks of size 2",
          ((1, 3), (1, 5), (2, 1), (2, 3), (2, 5), (3, 2), (3, 5), (4, 1), (4, 3), (5, 1), (5, 3),
           (5, 4)),
          {"defective-block", "defective-sink", "repeated-real"},
          found=1),
    Entry("jordan311-sink-6", 6,
          "20 links on 6 vehicles: eigenvalue 4 of multiplicity 5, Jordan blocks 3 + 1 + 1",
          ((1, 2), (1, 3), (1, 5), (2, 1), (2, 3), (2, 5), (3, 2), (3, 4), (3, 6), (4, 1), (4, 3),
           (4, 6), (5, 2), (5, 3), (5, 4), (5, 6), (6, 1), (6, 2), (6, 3), (6, 5)),
          {"defective-block", "defective-sink", "jordan-3", "repeated-real"},
          found=1),
    Entry("irrational-jordan2-sink-5", 5,
          "a defective irrational pair: (mu^2 - 5 mu + 5)^2, each root (5 +- sqrt 5)/2 in a "
          "Jordan block of size 2",
          ((1, 2), (2, 1), (2, 3), (2, 5), (3, 1), (3, 2), (3, 4), (4, 2), (4, 3), (5, 3)),
          {"defective-block", "defective-irrational", "defective-sink", "repeated-real"},
          found=1),
    Entry("complex-jordan2-sink-5", 5,
          "a defective complex pair: (mu^2 - 5 mu + 7)^2, (5 +- i sqrt 3)/2 each in a Jordan "
          "block of size 2",
          ((1, 2), (1, 5), (2, 3), (2, 4), (3, 4), (3, 5), (4, 1), (4, 5), (5, 2), (5, 4)),
          {"complex", "defective-block", "defective-complex", "defective-sink", "rational-rhs",
           "repeated-complex"},
          found=1),
    Entry("complex-jordan2-sink-6", 6,
          "a defective complex pair (mu^2 - 7 mu + 13)^2 beside a simple 2: b_max is finite and "
          "set by the repeated pair",
          ((1, 2), (1, 3), (2, 3), (2, 5), (2, 6), (3, 1), (3, 5), (3, 6), (4, 1), (4, 3), (4, 6),
           (5, 1), (5, 4), (5, 6), (6, 2), (6, 4)),
          {"complex", "defective-block", "defective-complex", "defective-sink", "rational-rhs",
           "repeated-complex"},
          found=1),
    Entry("jordan2-with-complex-5", 5,
          "a defective real 2 beside a simple complex pair 1 +- i in the same block: b_max "
          "finite",
          ((1, 3), (1, 4), (2, 5), (3, 2), (4, 3), (5, 1)),
          {"complex", "defective-block", "defective-sink", "rational-rhs", "repeated-real"},
          found=1),
    Entry("jordan3-with-complex-7", 7,
          "Jordan block of size 3 for eigenvalue 2 beside a simple complex pair, 7 vehicles",
          ((1, 2), (1, 4), (2, 3), (2, 5), (3, 7), (4, 5), (5, 6), (6, 2), (6, 3), (6, 4), (7, 1),
           (7, 2)),
          {"complex", "defective-block", "defective-sink", "jordan-3", "rational-rhs",
           "repeated-real"},
          found=6),
    Entry("jordan4-with-complex-7", 7,
          "Jordan block of size 4 for eigenvalue 2 beside the complex pair 1 +- i, 7 vehicles",
          ((1, 4), (2, 1), (2, 7), (3, 4), (3, 6), (4, 6), (5, 1), (5, 3), (6, 2), (7, 5)),
          {"complex", "defective-block", "defective-sink", "jordan-3", "rational-rhs",
           "repeated-real"},
          found=6),
    Entry("jordan3-with-cubic-7", 7,
          "Jordan block of size 3 for eigenvalue 2 beside an irreducible cubic with a complex "
          "pair",
          ((1, 3), (1, 7), (2, 6), (2, 7), (3, 4), (3, 6), (3, 7), (4, 5), (5, 1), (6, 4), (6, 5),
           (7, 2)),
          {"complex", "defective-block", "defective-sink", "jordan-3", "repeated-real"},
          found=6),
    Entry("jordan3-sink-8", 8,
          "8 vehicles, one strongly connected block: Jordan 3 for eigenvalue 2 beside 1, 4 and "
          "a complex pair",
          ((1, 2), (1, 3), (1, 8), (2, 5), (3, 6), (3, 7), (4, 2), (4, 8), (5, 8), (6, 8), (7, 6),
           (7, 8), (8, 1), (8, 4)),
          {"complex", "defective-block", "defective-sink", "jordan-3", "rational-rhs",
           "repeated-real"},
          found=6),
    Entry("int-weights-jordan2-sink-3", 3,
          "integer weights 1, 2, 3 on 3 vehicles: eigenvalue 6 defective",
          ((1, 2, "2"), (1, 3, "3"), (2, 1), (2, 3, "3"), (3, 1, "3")),
          {"defective-block", "defective-sink", "repeated-real", "weighted-integer"},
          found=3),
    Entry("int-weights-jordan2-sink-4", 4,
          "integer weights on 4 vehicles: eigenvalue 3 defective beside a simple 5",
          ((1, 3, "2"), (1, 4), (2, 1, "2"), (3, 1, "3"), (4, 2, "3")),
          {"defective-block", "defective-sink", "repeated-real", "weighted-integer"},
          found=3),
    Entry("half-weights-jordan2-sink-3", 3,
          "a 3-cycle with weights 1/2, 1/2, 2: eigenvalue 3/2 defective",
          ((1, 2, "1/2"), (2, 3, "1/2"), (3, 1, "2")),
          {"defective-block", "defective-sink", "repeated-real", "weighted-rational"},
          found=4),
    Entry("half-weights-jordan3-sink-4", 4,
          "weights 1/2 and 2 on 4 vehicles: eigenvalue 3/2 in a Jordan block of size 3",
          ((1, 4, "1/2"), (2, 1, "1/2"), (2, 3), (3, 1, "1/2"), (4, 2, "2")),
          {"defective-block", "defective-sink", "jordan-3", "repeated-real", "weighted-rational"},
          found=4),
    Entry("rational-weights-jordan2-sink-4", 4,
          "weights 1/2, 3/2, 2 on 4 vehicles: eigenvalue 5/2 defective beside a simple 3/2",
          ((1, 3, "1/2"), (1, 4, "1/2"), (2, 1, "3/2"), (3, 1), (3, 2, "2"), (4, 1, "1/2"),
           (4, 3, "1/2")),
          {"defective-block", "defective-sink", "repeated-real", "weighted-rational"},
          found=4),
    Entry("jordan2-nonsink-leader", 5,
          "a defective block (eigenvalue 3, Jordan 2) that is not a sink: all four vehicles "
          "also hear a leader 5",
          ((1, 3), (1, 5), (2, 4), (2, 5), (3, 1), (3, 2), (3, 5), (4, 3), (4, 5)),
          {"defective-block", "defective-nonsink", "repeated-real"},
          found=2),
    Entry("jordan3-nonsink-leader", 5,
          "a non-sink block with eigenvalue 3 in a Jordan block of size 3; every vehicle hears "
          "the leader 5",
          ((1, 4), (1, 5), (2, 3), (2, 4), (2, 5), (3, 1), (3, 4), (3, 5), (4, 2), (4, 5)),
          {"defective-block", "defective-nonsink", "jordan-3", "repeated-real"},
          found=2),
    Entry("jordan3-nonsink-cycle-sink", 8,
          "a non-sink block with a Jordan 3 (eigenvalue 2) that hears a directed 3-cycle "
          "(complex sink, b_max finite)",
          ((1, 2), (1, 4), (2, 5), (3, 2), (3, 4), (4, 3), (4, 6), (5, 1), (5, 6), (6, 7), (7, 8),
           (8, 6)),
          {"complex", "defective-block", "defective-nonsink", "jordan-3", "rational-rhs",
           "repeated-real"},
          found=2),
    Entry("jordan2-nonsink-undirected-pair", 6,
          "a non-sink defective block (eigenvalue 2) hearing an undirected pair",
          ((1, 2), (1, 3), (1, 4), (2, 1), (2, 5), (3, 4), (4, 2), (4, 5), (5, 6), (6, 5)),
          {"defective-block", "defective-nonsink", "repeated-real", "undirected-part"},
          found=2),
    Entry("irrational-jordan2-nonsink", 7,
          "a non-sink block with the defective irrational pair (mu^2 - 6 mu + 7)^2",
          ((1, 3), (1, 4), (1, 6), (1, 7), (2, 5), (3, 1), (3, 4), (3, 6), (4, 5), (4, 7), (5, 1),
           (5, 2), (5, 3), (5, 4), (6, 2), (6, 3)),
          {"defective-block", "defective-irrational", "defective-nonsink", "repeated-real"},
          found=8),
    Entry("half-weights-jordan2-nonsink", 4,
          "3 vehicles with weights 1/2, 3/2 on the links to the leader 4: non-sink eigenvalue 2 "
          "defective",
          ((1, 2, "1/2"), (1, 4, "1/2"), (2, 3), (3, 1), (3, 4, "3/2")),
          {"defective-block", "defective-nonsink", "repeated-real", "weighted-rational"},
          found=5),
    Entry("half-weights-jordan2-nonsink-4", 5,
          "rational weights, a non-sink block with eigenvalue 3/2 defective",
          ((1, 4), (1, 5, "1/2"), (2, 1, "3/2"), (2, 3, "1/2"), (3, 2, "3/2"), (4, 2, "1/2")),
          {"defective-block", "defective-nonsink", "repeated-real", "weighted-rational"},
          found=5),
    Entry("int-weights-jordan2-nonsink", 5,
          "integer weights 2 and 3, a non-sink block with eigenvalue 6 defective",
          ((1, 2), (1, 4, "3"), (2, 4, "3"), (2, 5, "3"), (3, 1, "2"), (3, 2), (3, 5, "3"),
           (4, 1), (4, 2, "2"), (4, 3)),
          {"defective-block", "defective-nonsink", "repeated-real", "weighted-integer"},
          found=7),
    Entry("jordan2-with-complex-nonsink", 6,
          "a non-sink block with a defective 2 and a complex pair of an irreducible cubic",
          ((1, 3), (1, 6), (2, 3), (2, 6), (3, 2), (3, 4), (3, 5), (4, 2), (4, 6), (5, 1),
           (5, 6)),
          {"complex", "defective-block", "defective-nonsink", "repeated-real"},
          found=2),
    Entry("rational-jordan2-with-complex-nonsink", 6,
          "rational weights, a non-sink block with a defective 5/2 and a complex pair",
          ((1, 3), (1, 4), (2, 3), (2, 4), (2, 5), (3, 1, "3/2"), (3, 2, "1/2"), (3, 6, "1/2"),
           (4, 2, "3/2"), (4, 6), (5, 1), (5, 3, "3/2"), (5, 4, "3/2"), (5, 6, "1/2")),
          {"complex", "defective-block", "defective-nonsink", "repeated-real",
           "weighted-rational"},
          found=5),
    Entry("jordan3-nonsink-undirected-triangle", 7,
          "the Jordan-3 block of jordan3-nonsink-leader hearing an undirected triangle",
          ((1, 4), (1, 5), (2, 3), (2, 4), (2, 5), (3, 1), (3, 4), (3, 5), (4, 2), (4, 5), (5, 6),
           (5, 7), (6, 5), (6, 7), (7, 5), (7, 6)),
          {"defective-block", "defective-nonsink", "jordan-3", "repeated-real",
           "undirected-part"},
          found=2),
    Entry("two-cycles-hear-a-leader", 7,
          "two identical 3-cycles, each with one vehicle hearing the leader 7: every block "
          "eigenvalue twice, no coupling",
          ((1, 2), (1, 7), (2, 3), (3, 1), (4, 5), (4, 7), (5, 6), (6, 4)),
          {"complex", "identical-components", "repeated-complex", "repeated-real"}),
    Entry("cycle-hears-cycle-hears-leader", 7,
          "identical 3-cycle blocks in series (1 hears 4, 4 hears 7): repeated complex pairs "
          "with a Jordan chain across blocks",
          ((1, 2), (1, 4), (2, 3), (3, 1), (4, 5), (4, 7), (5, 6), (6, 4)),
          {"complex", "coupled-jordan", "identical-components", "repeated-complex",
           "repeated-real"}),
    Entry("two-sink-cycles-and-listener", 7,
          "two identical sink 3-cycles and a vehicle hearing both: no globally reachable vertex",
          ((1, 2), (2, 3), (3, 1), (4, 5), (5, 6), (6, 4), (7, 1), (7, 4)),
          {"complex", "identical-components", "rational-rhs", "repeated-complex",
           "several-sinks"}),
    Entry("two-disjoint-cycles", 6,
          "two disjoint 3-cycles: two sinks, the complex pair twice",
          ((1, 2), (2, 3), (3, 1), (4, 5), (5, 6), (6, 4)),
          {"complex", "identical-components", "rational-rhs", "repeated-complex",
           "several-sinks"}),
    Entry("two-defective-blocks-hear-a-leader", 7,
          "two copies of the defective block of half-weights-jordan2-nonsink, both hearing the "
          "leader 7",
          ((1, 2, "1/2"), (1, 7, "1/2"), (2, 3), (3, 1), (3, 7, "3/2"), (4, 5, "1/2"),
           (4, 7, "1/2"), (5, 6), (6, 4), (6, 7, "3/2")),
          {"defective-block", "defective-nonsink", "identical-components", "repeated-real",
           "weighted-rational"}),
    Entry("defective-block-hears-its-copy", 7,
          "that defective block hearing a copy of itself, which hears the leader 7: a longer "
          "chain across blocks",
          ((1, 2, "1/2"), (1, 4, "1/2"), (2, 3), (3, 1), (3, 4, "3/2"), (4, 5, "1/2"),
           (4, 7, "1/2"), (5, 6), (6, 4), (6, 7, "3/2")),
          {"coupled-jordan", "defective-block", "defective-nonsink", "identical-components",
           "repeated-real", "weighted-rational"}),
    Entry("two-complex-defective-sinks", 10,
          "two disjoint copies of complex-jordan2-sink-5: each defective complex eigenvalue "
          "four times, two sinks",
          ((1, 2), (1, 5), (2, 3), (2, 4), (3, 4), (3, 5), (4, 1), (4, 5), (5, 2), (5, 4), (6, 7),
           (6, 10), (7, 8), (7, 9), (8, 9), (8, 10), (9, 6), (9, 10), (10, 7), (10, 9)),
          {"complex", "defective-block", "defective-complex", "defective-sink",
           "identical-components", "large", "rational-rhs", "repeated-complex", "several-sinks"}),
    Entry("two-jordan2-blocks-hear-a-leader", 9,
          "two copies of the block of jordan2-nonsink-leader hearing the leader 9",
          ((1, 3), (1, 9), (2, 4), (2, 9), (3, 1), (3, 2), (3, 9), (4, 3), (4, 9), (5, 7), (5, 9),
           (6, 8), (6, 9), (7, 5), (7, 6), (7, 9), (8, 7), (8, 9)),
          {"defective-block", "defective-nonsink", "identical-components", "large",
           "repeated-real"}),
    Entry("directed-torus-3x3", 9,
          "directed 3 x 3 torus: repeated complex and real eigenvalues inside one strongly "
          "connected, diagonalisable block",
          ((1, 2), (1, 4), (2, 3), (2, 5), (3, 1), (3, 6), (4, 5), (4, 7), (5, 6), (5, 8), (6, 4),
           (6, 9), (7, 1), (7, 8), (8, 2), (8, 9), (9, 3), (9, 7)),
          {"complex", "large", "rational-rhs", "repeated-complex", "repeated-real"}),
    Entry("defective-sink-and-isolated-vertex", 4,
          "the block of jordan2-sink-3 and an isolated vehicle 4: two sinks",
          ((1, 2), (1, 3), (2, 1), (3, 2)),
          {"defective-block", "defective-sink", "repeated-real", "several-sinks"}),
    Entry("listener-of-defective-sink-and-vertex", 5,
          "vehicle 5 hears the defective sink block and the isolated vehicle 4: two sinks",
          ((1, 2), (1, 3), (2, 1), (3, 2), (5, 1), (5, 4)),
          {"coupled-jordan", "defective-block", "defective-sink", "repeated-real",
           "several-sinks"}),
    Entry("cycle-and-jordan3-sinks-listener", 8,
          "a 3-cycle and the Jordan-3 block of jordan3-sink-4 as two sinks, vehicle 8 hears "
          "both",
          ((1, 2), (2, 3), (3, 1), (4, 7), (5, 6), (5, 7), (6, 4), (6, 7), (7, 5), (8, 1),
           (8, 4)),
          {"complex", "coupled-jordan", "defective-block", "defective-sink", "jordan-3",
           "rational-rhs", "repeated-real", "several-sinks"}),
)


def main(argv: list[str]) -> int:
    """Rerun ``SEARCH_RUNS[k]`` for each key given and print the findings as JSON lines."""
    root = str(Path(__file__).resolve().parents[2])
    if root not in sys.path:
        sys.path.insert(0, root)
    for key in argv or [str(k) for k in SEARCH_RUNS]:
        for finding in search(**SEARCH_RUNS[int(key)]):
            sys.stdout.write(json.dumps({"run": int(key), **finding}) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
