"""Benchmark of the Monte Carlo campaign engine on the default scenario.

Run from the project root::

    python benchmarks/bench_montecarlo.py [--runs 1000] [--repeats 3] [--big 10000]

Goals (issue 10), on this 2-core machine:

* the speedup of 2 Dask workers over 1: at least 1.7x;
* the overhead of Dask against a plain loop over the same batches in one process: at most
  10 % (both with one process doing the runs);
* ``--big`` runs (10,000 by default) in at most 3 minutes, cluster start included.

It also prints the runs per second per core and, from it, the projected time of a
10^6-run campaign on 64 cores. Each figure is the median of ``--repeats`` campaigns; the
loop and the Dask campaigns are interleaved, so that a slow spell of the machine hits both.
"Wall" is the campaign from the first batch sent to the last result; "total" adds starting
the cluster and loading the library in every worker. Exit status 1 when a goal is missed.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

from cpfkit.simulation.campaign import run_campaign
from cpfkit.simulation.scenario import default_scenario

SPEEDUP_GOAL = 1.7
OVERHEAD_GOAL = 0.10
BIG_GOAL = 180.0
PROJECTED_RUNS = 10**6
PROJECTED_CORES = 64


def _campaign(runs: int, **options: object) -> tuple[float, float]:
    start = time.perf_counter()
    result = run_campaign(default_scenario(), runs, 1, **options)
    return result.wall_time, time.perf_counter() - start


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=1000, help="runs per measured campaign")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--big", type=int, default=10_000, help="runs of the large campaign")
    args = parser.parse_args()
    batch = max(1, args.runs // 16)  # the batches Dask gets with 2 workers
    _campaign(50, engine="loop")  # build or find the library once
    samples: dict[str, list[tuple[float, float]]] = {"loop": [], "dask1": [], "dask2": []}
    for _ in range(args.repeats):
        samples["loop"].append(_campaign(args.runs, engine="loop", batch_size=batch))
        samples["dask1"].append(_campaign(args.runs, workers=1, batch_size=batch))
        samples["dask2"].append(_campaign(args.runs, workers=2, batch_size=batch))
    wall = {k: statistics.median(w for w, _ in v) for k, v in samples.items()}
    total = {k: statistics.median(t for _, t in v) for k, v in samples.items()}
    per_core = args.runs / wall["loop"]
    speedup = wall["dask1"] / wall["dask2"]
    overhead = wall["dask1"] / wall["loop"] - 1
    print(f"default scenario, {args.runs} runs per campaign, batches of {batch}, median of "
          f"{args.repeats}")
    print(f"{'engine':<22}{'wall [s]':>10}{'total [s]':>11}{'runs/s':>9}")
    for key, label in (("loop", "plain loop, 1 process"), ("dask1", "Dask, 1 worker"),
                       ("dask2", "Dask, 2 workers")):
        print(f"{label:<22}{wall[key]:>10.2f}{total[key]:>11.2f}{args.runs / wall[key]:>9.1f}")
    print(f"runs per second per core (plain loop): {per_core:.1f}")
    print(f"speedup of 2 workers over 1: {speedup:.2f}x on wall, "
          f"{total['dask1'] / total['dask2']:.2f}x on total (goal >= {SPEEDUP_GOAL}x on wall)")
    print(f"Dask overhead against the plain loop (1 worker): {100 * overhead:+.1f} % on wall "
          f"(goal <= {100 * OVERHEAD_GOAL:.0f} %)")
    big_wall, big_total = _campaign(args.big)
    print(f"{args.big} runs on the default cluster (one worker per core): {big_total:.1f} s "
          f"total, {big_wall:.1f} s wall (goal <= {BIG_GOAL:.0f} s total)")
    hours = PROJECTED_RUNS / (per_core * PROJECTED_CORES) / 3600
    print(f"projected: {PROJECTED_RUNS:,} runs on {PROJECTED_CORES} cores at {per_core:.1f} "
          f"runs/s per core = {hours * 60:.1f} min (perfect scaling, no cluster start)")
    missed = [name for name, ok in (("speedup", speedup >= SPEEDUP_GOAL),
                                    ("overhead", overhead <= OVERHEAD_GOAL),
                                    ("big campaign", big_total <= BIG_GOAL)) if not ok]
    if missed:
        print(f"goals missed: {', '.join(missed)}")
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
