"""Timing helper shared by the benchmark scripts."""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ["bench_main", "median_time"]


def bench_main(doc: str, bench: Callable[[Path, int], Any], report: Callable[[Any], str],
               argv: list[str] | None = None) -> int:
    """The command line of a benchmark script: ``--json`` and ``--repeat``, in a temporary
    working directory given to ``bench(work, repeat)``; its result printed by ``report``."""
    parser = argparse.ArgumentParser(description=doc,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", action="store_true", help="print JSON instead of text")
    parser.add_argument("--repeat", type=int, default=5, help="repetitions (default 5)")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="cpfkit-bench-") as tmp:
        result = bench(Path(tmp), args.repeat)
    print(json.dumps(result, indent=2) if args.json else report(result))
    return 0


def median_time(fn: Callable[[], object], repeats: int) -> float:
    """Median wall time [s] of ``repeats`` calls of ``fn``."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)
