"""Benchmark of the main job: ``cpfkit run`` cold, and ``cpfkit verify``.

Run from the project root::

    python benchmarks/bench_run.py [--repeats 3]

Goals (issue 8): ``cpfkit run`` of the default scenario in at most 20 s wall time cold
(a new process, an empty build cache, so gcc is included) and ``cpfkit verify`` in at most
10 s, on a 2-core machine. Each figure is the median of ``--repeats`` whole-process runs,
and is set against a baseline measured in the same run, interleaved with it so that a slow
spell of the machine hits both:

* ``cpfkit run`` against the same work done the way it was done before the command
  existed, one command after the other: ``cpfkit verify --jobs 1``, ``cpfkit eigen --exact
  --link-failures``, ``cpfkit codegen`` and ``cpfkit simulate`` (cold cache), without the
  figures and the report;
* ``cpfkit verify`` (one worker per CPU) against ``cpfkit verify --jobs 1``.

It also prints the median stage times that ``cpfkit run`` records in ``summary.json``.
Exit status 1 when a goal is missed.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

RUN_GOAL = 20.0
VERIFY_GOAL = 10.0


def _cpfkit(*args: str, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "cpfkit", *args], capture_output=True,
                          text=True, env=env, check=False)


def _timed(*commands: tuple[str, ...], codes: tuple[int, ...] = (0,)) -> float:
    """Wall time of running ``commands`` one after the other, each in a cold build cache."""
    with tempfile.TemporaryDirectory(prefix="cpfkit-bench-") as tmp:
        env = {**os.environ, "CPFKIT_CACHE_DIR": str(Path(tmp) / "cache")}
        start = time.perf_counter()
        for k, command in enumerate(commands):
            args = [a.replace("{tmp}", tmp).replace("{k}", str(k)) for a in command]
            done = _cpfkit(*args, env=env)
            if done.returncode not in codes:
                raise SystemExit(f"{' '.join(args)} exited {done.returncode}:\n{done.stderr}")
        return time.perf_counter() - start


def _run_stages() -> dict[str, float]:
    with tempfile.TemporaryDirectory(prefix="cpfkit-bench-") as tmp:
        env = {**os.environ, "CPFKIT_CACHE_DIR": str(Path(tmp) / "cache")}
        done = _cpfkit("run", "--out", f"{tmp}/out", "--format", "json", env=env)
        if done.returncode != 0:
            raise SystemExit(f"cpfkit run exited {done.returncode}:\n{done.stderr}")
        return json.loads(done.stdout)["stage_seconds"]


RUN = (("run", "--out", "{tmp}/out"),)
SERIAL = (("verify", "--jobs", "1"),
          ("eigen", "--edges", "1:2,2:3,3:1", "-a", "2", "-b", "1", "--radii", "2,3,4",
           "--exact", "--link-failures"),
          ("codegen", "--out", "{tmp}/c"),
          ("simulate", "--out", "{tmp}/sim"))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    run_times, serial_times, verify_times, verify_serial = [], [], [], []
    stages: list[dict[str, float]] = []
    for _ in range(args.repeats):
        run_times.append(_timed(*RUN))
        serial_times.append(_timed(*SERIAL))
        verify_times.append(_timed(("verify",)))
        verify_serial.append(_timed(("verify", "--jobs", "1")))
        stages.append(_run_stages())
    med = statistics.median
    rows = [
        ("cpfkit run, cold (default scenario)", med(run_times), RUN_GOAL,
         "verify --jobs 1 + eigen + codegen + simulate, cold", med(serial_times)),
        ("cpfkit verify (one worker per CPU)", med(verify_times), VERIFY_GOAL,
         "cpfkit verify --jobs 1", med(verify_serial)),
    ]
    print(f"{os.cpu_count()} CPUs; medians of {args.repeats} whole-process runs, interleaved")
    print(f"{'measure':<38} {'median':>8} {'goal':>6}  {'baseline':<52} {'median':>8} {'ratio':>6}")
    missed = False
    for name, value, goal, base_name, base in rows:
        missed |= value > goal
        print(f"{name:<38} {value:7.2f}s {goal:5.0f}s  {base_name:<52} {base:7.2f}s "
              f"{value / base:6.2f}{'  MISSED' if value > goal else ''}")
    print("cpfkit run stage times (median s; the claims overlap the other stages):")
    for stage in stages[0]:
        print(f"  {stage:<10} {med(s[stage] for s in stages):7.2f}")
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
