"""Benchmark of the batched fleet kernels: replicas of a fleet in the vector lanes.

Run from the repository root::

    python benchmarks/bench_batch.py          # ~30 s
    python benchmarks/bench_batch.py --json   # the same figures as JSON
    CPFKIT_BENCH_CAMPAIGN=10000 python benchmarks/bench_batch.py   # + a 10,000-run campaign

For fleets of n = 3 and n = 100 robots on circles (a directed ring), robot-steps per
second on one core of:

* ``scalar``: ``cpf_fleet_run``, one replica at a time (the baseline, in the same run);
* ``generic``: the batch kernel in GCC vector extensions with libm per lane (W = 4);
* ``avx2`` (W = 4) and ``avx512`` (W = 8): the batch kernel with libmvec,

each over the same number of RK4 steps of the same fleet, the calls interleaved (one of
each per repeat); rates are medians of the repeats, and ratios against ``scalar`` the
medians of each repeat's own ratio. A kernel this CPU lacks is left out.

With ``CPFKIT_BENCH_CAMPAIGN=RUNS`` it also times the default campaign end to end
(``run_campaign`` on a LocalCluster of one worker per core, startup included), once
with the scalar kernel and once with the widest batched one, and checks that their
outcomes are the same.
"""

from __future__ import annotations

import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from timing import bench_main, median_time

from cpfkit.codegen.batch import WIDTHS, load_batch_library
from cpfkit.simulation.c_backend import fleet_library
from cpfkit.simulation.scenario import Robot, Scenario
from cpfkit.symbolic.path import Circle

#: Robot-steps of one timed call: long enough that the call's setup does not count.
ROBOT_STEPS = 600_000


def _fleet(n: int):
    robots = [Robot(Circle(radius=2.0 + 0.05 * i), x=0.0, y=-5.0, psi=0.0, v=0.2)
              for i in range(n)]
    return Scenario(robots, [[i + 1, (i + 1) % n + 1] for i in range(n)], duration=10.0)


def _rates(batch, n: int, repeat: int) -> dict:
    """Robot-steps/s of the scalar C and of each kernel for a fleet of n robots.

    The calls are interleaved, one of each per repeat, so that each repeat's ratios
    compare timings taken moments apart; the rates are medians over the repeats, and
    the ratios medians of the repeats' own ratios (paired, so that a slow spell of this
    shared machine moves both sides of a ratio together)."""
    scenario = _fleet(n)
    fleet = scenario.fleet_data()
    steps = ROBOT_STEPS // n
    session = fleet_library(scenario.law, fleet.family).session(fleet)
    buffer = np.empty((steps, n, 7))
    calls = {"scalar": (lambda: session.run(np.array(fleet.initial, dtype=float), steps,
                                            buffer), 1)}
    for kernel in batch.kernels():
        width = WIDTHS[kernel]
        calls[kernel] = (lambda k=kernel, w=width: batch.run(k, [fleet] * w, steps), width)
    times: dict[str, list[float]] = {k: [] for k in calls}
    for _ in range(repeat):
        for kernel, (call, _width) in calls.items():
            times[kernel].append(median_time(call, 1))
    rates = {k: n * steps * calls[k][1] / statistics.median(t) for k, t in times.items()}
    ratio = {k: statistics.median(base * calls[k][1] / t
                                  for base, t in zip(times["scalar"], times[k], strict=True))
             for k in times}
    return {"steps": steps, "robot_steps_per_s": rates, "ratio": ratio}


def _campaign(runs: int) -> dict:
    """The default campaign end to end, scalar against the widest batched kernel."""
    from cpfkit.simulation.campaign import kernel_of, run_campaign
    from cpfkit.simulation.scenario import default_scenario

    scenario = default_scenario()
    out = {}
    records = {}
    for kernel in ("scalar", kernel_of(scenario, "auto")):
        start = time.perf_counter()
        result = run_campaign(scenario, runs, 1, kernel=kernel)
        out[kernel] = {"seconds": time.perf_counter() - start,
                       "runs_per_s": runs / result.wall_time, "workers": result.workers}
        records[kernel] = [(r.outcome, r.converged, r.crossings) for r in result.records]
    best = next(k for k in out if k != "scalar")
    out["speedup"] = out["scalar"]["seconds"] / out[best]["seconds"]
    out["same_outcomes"] = records["scalar"] == records[best]
    return out


def bench(work: Path, repeat: int) -> dict:
    del work
    out: dict = {}
    batch = load_batch_library()
    for n in (3, 100):
        out[f"n={n}"] = _rates(batch, n, repeat)
    runs = int(os.environ.get("CPFKIT_BENCH_CAMPAIGN", "0"))
    if runs > 0:
        out["campaign"] = {"runs": runs, **_campaign(runs)}
    return out


def report(result: dict) -> str:
    lines = ["   fleet   kernel   M robot-steps/s per core   vs scalar"]
    campaign = result.pop("campaign", None)
    for fleet, data in result.items():
        for kernel, rate in data["robot_steps_per_s"].items():
            lines.append(f"{fleet:>8} {kernel:>8} {rate / 1e6:>20.2f} "
                         f"{data['ratio'][kernel]:>14.2f}x")
    if campaign:
        lines.append(f"default campaign, {campaign['runs']} runs, end to end:")
        for kernel, data in campaign.items():
            if isinstance(data, dict):
                lines.append(f"  {kernel:>8}: {data['seconds']:7.1f} s, {data['runs_per_s']:7.1f} "
                             f"runs/s on {data['workers']} workers")
        lines.append(f"  speedup {campaign['speedup']:.2f}x; same outcomes: "
                     f"{campaign['same_outcomes']}")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(bench_main(__doc__, bench, report))
