"""Benchmark of the eigen report (``cpfkit eigen`` without ``--exact``).

Run from the project root::

    python benchmarks/bench_eigen.py [--repeats 5]

Goals (issue 3): a 1,000-vehicle report in at most 1 s, a 10,000-vehicle
leader-follower hierarchy (a tree plus small cycles) in at most 2 s. Each
case reports the median of ``--repeats`` runs and its ratio to a baseline
measured in the same run:

* n = 1,000: ``numpy.linalg.eigvals`` of the dense Laplacian (what a plain
  eigen-analysis costs);
* n = 10,000: a dense eigen-decomposition is out of reach (about 1000 times the
  n = 1,000 cost by the n^3 law), so the baseline is the unavoidable graph pass,
  ``scipy.sparse.csgraph.connected_components`` on the same graph.

The report time includes formatting the text table; building the Digraph
from an edge array is timed separately. The last row (no goal) adds
``--link-failures`` to the 10,000-vehicle hierarchy. Exit status 1 when a goal
is missed.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
from scipy.sparse.csgraph import connected_components
from timing import median_time

from cpfkit.coordination import eigen_report
from cpfkit.graph import Digraph
from cpfkit.reports.eigen import format_eigen_report


def strongly_connected(n: int, rng: np.random.Generator) -> np.ndarray:
    """A ring 1 <- 2 <- ... <- n <- 1 plus 2n random chords: one n x n SCC block (worst case)."""
    ring = np.column_stack([np.arange(1, n + 1), np.roll(np.arange(1, n + 1), -1)])
    chords = rng.integers(1, n + 1, size=(4 * n, 2))
    chords = chords[chords[:, 0] != chords[:, 1]]
    keys = {(int(i), int(j)) for i, j in ring}
    extra = [(int(i), int(j)) for i, j in chords if (int(i), int(j)) not in keys]
    extra = list(dict.fromkeys(extra))[:2 * n]
    return np.vstack([ring, np.array(extra, dtype=np.int64)])


def leader_follower(n: int, rng: np.random.Generator, cycle_every: int = 10) -> np.ndarray:
    """Leader 1; vehicle v listens to a random earlier vehicle; every ``cycle_every``-th
    vehicle closes a 3-cycle with the next two (small SCCs inside the tree)."""
    v = np.arange(2, n + 1)
    parents = (rng.random(n - 1) * (v - 1)).astype(np.int64) + 1
    edges = [np.column_stack([v, parents])]
    starts = np.arange(2, n - 2, cycle_every)
    edges.append(np.column_stack([starts, starts + 1]))
    edges.append(np.column_stack([starts + 1, starts + 2]))
    edges.append(np.column_stack([starts + 2, starts]))
    return np.unique(np.vstack(edges), axis=0)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    rng = np.random.default_rng(2005)
    hierarchy = leader_follower(10_000, rng)
    cases = [
        ("1,000 vehicles, strongly connected", 1000, strongly_connected(1000, rng), 1.0, False),
        ("1,000 vehicles, leader-follower", 1000, leader_follower(1000, rng), 1.0, False),
        ("10,000 vehicles, leader-follower", 10_000, hierarchy, 2.0, False),
        ("10,000 leader-follower --link-failures", 10_000, hierarchy, None, True),
    ]
    rows = []
    ok = True
    for name, n, edges, goal, links in cases:
        weights = rng.uniform(0.5, 2.0, edges.shape[0])
        build = median_time(lambda e=edges, w=weights, n=n: Digraph(n, e, w), args.repeats)
        graph = Digraph(n, edges, weights)

        def report(g: Digraph = graph, links: bool = links) -> str:
            return format_eigen_report(eigen_report(g, 2.0, 1.0, link_failures=links))

        report()  # warm-up (imports, caches)
        t = median_time(report, args.repeats)
        if n <= 2000:
            dense = np.array(graph.laplacian())
            base_name = "numpy eigvals(dense L)"
            base = median_time(lambda d=dense: np.linalg.eigvals(d), args.repeats)
        else:
            A = graph.adjacency(sparse=True)
            base_name = "scipy SCC pass"
            base = median_time(lambda A=A: connected_components(A, directed=True,
                                                                 connection="strong"),
                               args.repeats)
        r = eigen_report(graph, 2.0, 1.0)
        sccs = connected_components(graph.adjacency(sparse=True), directed=True,
                                    connection="strong")[0]
        met = "-" if goal is None else ("yes" if t <= goal else "NO")
        rows.append((name, f"{graph.m}", f"{sccs}", f"{build:.4f}", f"{t:.3f}",
                     "-" if goal is None else f"{goal:.1f}", met, base_name, f"{base:.4f}",
                     f"{t / base:.2f}", "yes" if r.coordinated else "no"))
        ok &= goal is None or t <= goal
    header = ("case", "edges", "SCCs", "build [s]", "report [s]", "goal [s]", "met", "baseline",
              "baseline [s]", "ratio", "coordinated")
    widths = [max(len(str(row[i])) for row in [header, *rows]) for i in range(len(header))]
    print(f"medians of {args.repeats} runs (a = 2, b = 1, no --exact)")
    for row in [header, *rows]:
        print("  ".join(str(c).ljust(w) for c, w in zip(row, widths, strict=True)))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
