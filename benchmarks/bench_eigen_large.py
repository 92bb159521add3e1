"""Benchmark of the large sparse block analysis (issue 23): one strongly connected block.

Run from the project root::

    python benchmarks/bench_eigen_large.py [--repeats 3] [--big-repeats 1] [--threads 1]

Each case analyses the block ``L_XX`` of a single strongly connected component with
:func:`cpfkit.coordination.large_block.large_block_analysis` (a = 2, b = 1) and reports the
median wall time of ``--repeats`` runs (``--big-repeats`` for n = 100,000), the peak
memory of the analysis (``ru_maxrss`` of a fresh worker process after the analysis minus
before it, so imports and building the graph are not counted), and the verdict. The
baseline, measured in the same run, is the dense method at n = 1,000 on the same kind of
graph: ``numpy.linalg.eigvals`` of the dense block, the structural zero removed, (17) and
the roots (what the eigen report does per block today); every other time is given as a
ratio to it. The graphs:

* ``ring``: the directed ring 1 <- 2 <- ... <- n <- 1, unit weights (circulant: closed
  form under ``auto``; ``shift-invert`` forces the general sparse method on it);
* ``weighted ring``: the same ring with weights uniform in [0.5, 2] (not circulant:
  the general shift-invert method, bandwidth 1);
* ``random``: the ring plus 2n random chords, weights uniform in [0.5, 2] (the family
  of ``bench_eigen.strongly_connected``): no narrow band, so the matrix-vector route up to
  ``limits.LARGE_BLOCK_KRYLOV_MAX_VEHICLES`` and a refusal beyond (its time is the time
  to refuse).

Every case runs in its own worker process (``--threads`` BLAS threads; 1 by default, so
that timings on a shared machine are repeatable). The script is not part of the test suite.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from timing import median_time

from cpfkit.coordination.large_block import large_block_analysis, sparse_block_laplacian
from cpfkit.errors import LimitError
from cpfkit.graph.digraph import Digraph
from cpfkit.graph.spectrum import block_structure

A_GAIN, B_GAIN = 2.0, 1.0
CASES = [  # (graph, n, method)
    ("ring", 1000, "dense"), ("ring", 1000, "auto"), ("ring", 1000, "shift-invert"),
    ("weighted ring", 1000, "dense"), ("weighted ring", 1000, "auto"),
    ("random", 1000, "dense"), ("random", 1000, "shift-invert"), ("random", 1000, "krylov"),
    ("ring", 10_000, "auto"), ("ring", 10_000, "shift-invert"),
    ("weighted ring", 10_000, "auto"), ("random", 10_000, "auto"),
    ("ring", 100_000, "auto"), ("ring", 100_000, "shift-invert"),
    ("weighted ring", 100_000, "auto"), ("random", 100_000, "auto"),
]


def strongly_connected(n: int, rng: np.random.Generator) -> np.ndarray:
    """A ring 1 <- 2 <- ... <- n <- 1 plus 2n distinct random chords (bench_eigen's family)."""
    v = np.arange(1, n + 1)
    ring = np.column_stack([v, np.roll(v, -1)])
    chords = rng.integers(1, n + 1, size=(4 * n, 2))
    chords = chords[chords[:, 0] != chords[:, 1]]
    keys = np.unique(chords[:, 0] * (n + 1) + chords[:, 1])
    keys = np.setdiff1d(keys, ring[:, 0] * (n + 1) + ring[:, 1])
    keys = rng.permutation(keys)[:2 * n]
    return np.vstack([ring, np.column_stack([keys // (n + 1), keys % (n + 1)])])


def graph_of(kind: str, n: int) -> Digraph:
    rng = np.random.default_rng(2023)
    v = np.arange(1, n + 1)
    if kind == "random":
        edges = strongly_connected(n, rng)
    else:
        edges = np.column_stack([v, np.roll(v, -1)])
    weights = np.ones(n) if kind == "ring" else rng.uniform(0.5, 2.0, edges.shape[0])
    return Digraph(n, edges, weights)


def block(kind: str, n: int) -> tuple[object, bool]:
    """The sparse block of the graph's one strongly connected component."""
    graph = graph_of(kind, n)
    structure = block_structure(graph)
    return sparse_block_laplacian(graph, structure, 0), bool(structure.components.sink[0])


def reference_rhs(kind: str, n: int) -> tuple[float, str] | None:
    """An independent value of rhs where one is known without a dense solve.

    The ring's ratio is ``1 + cos(2 pi j / n)``, largest at j = 1. A weighted ring's
    eigenvalues solve ``prod(1 - mu / w_i) = 1``; near 0, ``mu = -i phi / s1 + phi^2 s2 /
    (2 s1^3) + ...`` with ``s1 = sum 1/w``, ``s2 = sum 1/w^2``, so its ratio tends to
    ``2 s1 / s2`` there (the rhs found must come close to it from below).
    """
    if kind == "ring":
        return 1.0 + float(np.cos(2 * np.pi / n)), "exact"
    if kind == "weighted ring":
        w = graph_of(kind, n).weights
        return 2.0 * float(np.sum(1 / w) / np.sum(1 / w**2)), "limit near 0"
    return None


def dense_analysis(L: object, sink: bool) -> dict[str, object]:
    """The dense method: every eigenvalue of the block, then (17) and the roots."""
    from cpfkit.coordination.closed_loop import quadratic_roots
    from cpfkit.coordination.condition17 import condition17_from_rhs, im2_over_re

    mu = np.linalg.eigvals(L.toarray())
    if sink:
        mu = np.delete(mu, int(np.argmin(np.abs(mu))))
    rhs = float(np.max(im2_over_re(mu)))
    c = condition17_from_rhs(rhs, A_GAIN, B_GAIN)
    l1, l2 = quadratic_roots(mu, A_GAIN, B_GAIN)
    abscissa = float(max(l1.real.max(), l2.real.max()))
    return {"route": "dense numpy eigvals", "rhs": rhs, "b_max": c.b_max, "holds": c.holds,
            "hurwitz": abscissa < 0, "abscissa": abscissa, "agree": None, "certified": None}


def worker(kind: str, n: int, method: str, repeats: int) -> dict[str, object]:
    """Run one case in this process; return its time, memory and verdict."""
    L, sink = block(kind, n)
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    outcome: dict[str, object] = {}

    def run() -> None:
        if method == "dense":
            outcome.update(dense_analysis(L, sink))
            return
        try:
            r = large_block_analysis(L, sink, A_GAIN, B_GAIN, method=method)
        except LimitError as exc:
            outcome.update({"route": "refused", "refusal": str(exc)})
            return
        outcome.update({"route": r.method, "rhs": r.rhs, "b_max": r.b_max, "holds": r.holds,
                        "hurwitz": r.hurwitz, "abscissa": r.abscissa, "agree": r.agree,
                        "certified": r.certified, "max_residual": r.max_residual})

    seconds = median_time(run, repeats)
    after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    outcome.update({"seconds": seconds, "peak_mb": max(after - before, 0) / 1024.0,
                    "repeats": repeats})
    return outcome


def spawn(kind: str, n: int, method: str, repeats: int, threads: int) -> dict[str, object]:
    env = dict(os.environ, OPENBLAS_NUM_THREADS=str(threads), OMP_NUM_THREADS=str(threads))
    args = [sys.executable, str(Path(__file__).resolve()), "--worker",
            json.dumps([kind, n, method, repeats])]
    start = time.perf_counter()
    done = subprocess.run(args, capture_output=True, text=True, env=env, check=False)
    if done.returncode != 0:
        return {"route": "FAILED", "error": done.stderr.strip().splitlines()[-1:],
                "seconds": time.perf_counter() - start, "peak_mb": 0.0, "repeats": 0}
    return json.loads(done.stdout.strip().splitlines()[-1])


def _fmt(value: object, spec: str = ".6g") -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return format(value, spec)
    return str(value)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--big-repeats", type=int, default=1,
                        help="repeats of the n = 100,000 cases (default 1)")
    parser.add_argument("--threads", type=int, default=1, help="BLAS threads per worker")
    parser.add_argument("--json", action="store_true", help="print JSON instead of text")
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        kind, n, method, repeats = json.loads(args.worker)
        print(json.dumps(worker(kind, n, method, repeats)))
        return 0
    rows = []
    baseline: dict[str, float] = {}
    for kind, n, method in CASES:
        repeats = args.big_repeats if n >= 100_000 else args.repeats
        result = spawn(kind, n, method, repeats, args.threads)
        result.update({"graph": kind, "n": n, "method": method})
        if method == "dense" and n == 1000:
            baseline[kind] = float(result["seconds"])
        rows.append(result)
        print(f"  {kind:>13} n={n:<7} {method:<12} {result['seconds']:9.3f} s",
              file=sys.stderr, flush=True)
    for row in rows:
        base = baseline.get(str(row["graph"]))
        row["ratio"] = row["seconds"] / base if base else None
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    header = ("graph", "n", "method", "time [s]", "x dense@1e3", "peak [MB]", "rhs",
              "reference rhs", "b_max", "(17)", "Hurwitz", "abscissa", "agree", "certain",
              "route")
    table = [header]
    for r in rows:
        ref = reference_rhs(str(r["graph"]), int(r["n"]))
        table.append((r["graph"], f"{r['n']:,}", r["method"], _fmt(r["seconds"], ".3f"),
                      _fmt(r["ratio"], ".3g"), _fmt(r["peak_mb"], ".0f"),
                      _fmt(r.get("rhs"), ".12g"),
                      "-" if ref is None else f"{ref[0]:.12g} ({ref[1]})",
                      _fmt(r.get("b_max"), ".10g"), _fmt(r.get("holds")),
                      _fmt(r.get("hurwitz")), _fmt(r.get("abscissa"), ".10g"),
                      _fmt(r.get("agree")), _fmt(r.get("certified")), str(r["route"])))
    widths = [max(len(str(row[i])) for row in table) for i in range(len(header) - 1)]
    print(f"a = {A_GAIN}, b = {B_GAIN}; medians of {args.repeats} runs ({args.big_repeats} at "
          f"n = 100,000); {args.threads} BLAS thread(s) per worker; baseline: the dense method "
          "at n = 1,000 on the same graph")
    for row in table:
        print("  ".join(str(c).ljust(w) for c, w in zip(row[:-1], widths, strict=True)),
              row[-1])
    for r in rows:
        if r.get("refusal"):
            print(f"\n{r['graph']}, n = {r['n']:,}: {r['refusal']}")
        if r.get("error"):
            print(f"\n{r['graph']}, n = {r['n']:,}: worker failed: {r['error']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
