"""Benchmark of the batched fleet kernels: replicas of a fleet in the vector lanes.

Run from the repository root::

    python benchmarks/bench_batch.py          # ~30 s
    python benchmarks/bench_batch.py --json   # the same figures as JSON

For fleets of n = 3 and n = 100 robots on circles (a directed ring), robot-steps per
second on one core of:

* ``scalar``: ``cpf_fleet_run``, one replica at a time (the baseline, in the same run);
* ``generic``: the batch kernel in GCC vector extensions with libm per lane (W = 4);
* ``avx2`` (W = 4) and ``avx512`` (W = 8): the batch kernel with libmvec,

each over the same number of RK4 steps of the same fleet, median of the repeats. A
kernel this CPU lacks is left out. Ratios are against ``scalar``.
"""

from __future__ import annotations

import sys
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
    """Robot-steps/s of the scalar C and of each kernel for a fleet of n robots."""
    scenario = _fleet(n)
    fleet = scenario.fleet_data()
    steps = ROBOT_STEPS // n
    session = fleet_library(scenario.law, fleet.family).session(fleet)
    buffer = np.empty((steps, n, 7))

    def scalar() -> None:
        session.run(np.array(fleet.initial, dtype=float), steps, buffer)

    rates = {"scalar": n * steps / median_time(scalar, repeat)}
    for kernel in batch.kernels():
        width = WIDTHS[kernel]
        seconds = median_time(lambda k=kernel, w=width: batch.run(k, [fleet] * w, steps),
                              repeat)
        rates[kernel] = n * steps * width / seconds
    return {"steps": steps, "robot_steps_per_s": rates,
            "ratio": {k: v / rates["scalar"] for k, v in rates.items()}}


def bench(work: Path, repeat: int) -> dict:
    del work
    out = {}
    batch = load_batch_library()
    for n in (3, 100):
        out[f"n={n}"] = _rates(batch, n, repeat)
    return out


def report(result: dict) -> str:
    lines = ["   fleet   kernel   M robot-steps/s per core   vs scalar"]
    for fleet, data in result.items():
        for kernel, rate in data["robot_steps_per_s"].items():
            lines.append(f"{fleet:>8} {kernel:>8} {rate / 1e6:>20.2f} "
                         f"{data['ratio'][kernel]:>14.2f}x")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(bench_main(__doc__, bench, report))
