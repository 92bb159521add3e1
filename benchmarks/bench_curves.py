"""Benchmarks of general paths in the generated C (medians, ratios from one run).

Run from the repository root::

    python benchmarks/bench_curves.py          # ~1 minute
    python benchmarks/bench_curves.py --json   # the same figures as JSON

Figures:

1. codegen + gcc time and code size of the package of a closed waypoint path with
   m = 10, 100 and 1000 spline segments (3 robots on translated copies), against
   the package of circles (the baseline, measured in the same run); "first" is the
   first codegen of a path in the process, which builds its CasADi Functions, and
   "codegen" the median of the later ones;
2. ns per ``cpf_controller`` call on those paths, against a circle (the baseline),
   and robot-steps/s of ``cpf_fleet_run`` for the same 3-robot fleets.

The segment lookup is a binary search (CasADi's ``casadi_low``, lookup mode 2), so
the call time should grow like log m. Every compilation uses ``gcc -std=c99 -O2``,
as the package's Makefile does.
"""

from __future__ import annotations

import math
import shutil
import statistics
import subprocess
import sys
from pathlib import Path

import numpy as np
from timing import bench_main, median_time

from cpfkit.codegen.package import generate_package, write_package
from cpfkit.simulation.scenario import Robot, Scenario
from cpfkit.symbolic.curve import CurvePath
from cpfkit.symbolic.path import Circle
from cpfkit.symbolic.spline import waypoint_curve

HERE = Path(__file__).resolve().parent
CFLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic"]
SEGMENTS = (10, 100, 1000)
GAINS = [1.0, 0.8, 1.0, 2.0, 0.5, 2.0, 1.0]


def _run(cmd: list[str], cwd: Path) -> str:
    return subprocess.run(cmd, cwd=cwd, check=True, capture_output=True, text=True).stdout


def _wavy_loop(m: int) -> list[list[float]]:
    """m waypoints of a closed wavy loop of radius ~ 20 m (m segments of the spline)."""
    th = 2 * math.pi * np.arange(m) / m
    r = 20.0 + 1.5 * np.sin(7 * th)
    return np.column_stack([r * np.cos(th), r * np.sin(th)]).tolist()


def scenarios() -> dict[str, Scenario]:
    """The baseline (circles) and one curve scenario per segment count."""
    out = {"circle": Scenario([Robot(Circle(radius=20.0 + k), x=21.0 + k, y=0.0, psi=1.5,
                                     v=0.5) for k in range(3)], [[1, 2], [2, 3], [3, 1]],
                              leader_speed=0.02, duration=10.0)}
    for m in SEGMENTS:
        curve = waypoint_curve(_wavy_loop(m), closed=True)
        robots = [Robot(CurvePath(curve, translate=(0.0, 2.0 * k), template="loop"),
                        x=21.0, y=2.0 * k, psi=1.5, v=0.5) for k in range(3)]
        out[f"m{m}"] = Scenario(robots, [[1, 2], [2, 3], [3, 1]], leader_speed=0.5,
                                duration=10.0)
    return out


def _inputs(scenario: Scenario, count: int = 2000, seed: int = 1) -> np.ndarray:
    """Controller inputs near the paths: 22 numbers per row (see bench_curves_main.c)."""
    rng = np.random.default_rng(seed)
    fleet = scenario.fleet_data()
    rows = []
    for k in range(count):
        i = k % scenario.n
        path = scenario.robots[i].path
        s = rng.uniform(0.0, 100.0)
        tau = path.parameter_at(s)
        x, y = (float(v) for v in path.points(np.array(tau)))
        state = [x + rng.uniform(-1, 1), y + rng.uniform(-1, 1), rng.uniform(-3, 3),
                 rng.uniform(0.1, 1.0), rng.uniform(-1, 1), s, tau]
        rows.append([*state, *fleet.paths[i], *GAINS, 0.5, 0.0, rng.uniform(-1, 1)])
    return np.array(rows)


def bench(work: Path, repeat: int) -> dict[str, dict[str, float]]:
    out: dict[str, dict[str, float]] = {}
    for name, scenario in scenarios().items():
        fleet = scenario.fleet_data()
        d = work / name
        d.mkdir()
        first = median_time(lambda fleet=fleet: generate_package(fleet), 1)  # builds the graphs
        gen = median_time(lambda fleet=fleet: generate_package(fleet), repeat)
        write_package(generate_package(fleet), d)
        for source in ("bench_curves_main.c", "bench_util.h"):
            shutil.copy(HERE / source, d)

        def compile_all(d=d):
            _run(["gcc", *CFLAGS, "-o", "bench", "bench_curves_main.c", "cpf.c", "cpf_gen.c",
                  "-lm"], d)

        cc = median_time(compile_all, repeat)
        _run(["gcc", *CFLAGS, "-c", "cpf_gen.c", "cpf.c"], d)
        text = _run(["size", "cpf_gen.o", "cpf.o"], d).splitlines()[1:]
        np.savetxt(d / "inputs.txt", _inputs(scenario), fmt="%.17g")
        np.savetxt(d / "fleet.txt", _inputs(scenario, count=3), fmt="%.17g")
        calls = [float(_run(["./bench", "call", "inputs.txt"], d)) for _ in range(repeat)]
        steps = [float(_run(["./bench", "fleet", "fleet.txt", "200000"], d))
                 for _ in range(repeat)]
        segments = getattr(getattr(scenario.robots[0].path, "curve", None), "segments", 0)
        out[name] = {"segments": segments, "first_codegen_s": first, "codegen_s": gen,
                     "gcc_s": cc,
                     "codegen_plus_gcc_s": gen + cc,
                     "controller_text_bytes": sum(int(r.split()[0]) for r in text),
                     "controller_ns": statistics.median(calls),
                     "robot_steps_per_s": statistics.median(steps)}
    base = out["circle"]
    for r in out.values():
        r["controller_ns_over_circle"] = r["controller_ns"] / base["controller_ns"]
        r["codegen_plus_gcc_over_circle"] = r["codegen_plus_gcc_s"] / base["codegen_plus_gcc_s"]
    return out


def _report(r: dict[str, dict[str, float]]) -> str:
    lines = ["cpfkit general paths in C (medians; gcc -O2; baseline: circles, same run)",
             f"{'path':>8} {'segments':>8} {'first s':>8} {'codegen s':>10} {'gcc s':>7} "
             f"{'total/circle':>12} "
             f"{'.text KiB':>9} {'ns/call':>8} {'/circle':>7} {'M robot-steps/s':>15}"]
    for name, x in r.items():
        lines.append(f"{name:>8} {x['segments']:>8} {x['first_codegen_s']:>8.2f} "
                     f"{x['codegen_s']:>10.3f} {x['gcc_s']:>7.2f} "
                     f"{x['codegen_plus_gcc_over_circle']:>12.2f} "
                     f"{x['controller_text_bytes'] / 1024:>9.1f} {x['controller_ns']:>8.0f} "
                     f"{x['controller_ns_over_circle']:>7.2f} "
                     f"{x['robot_steps_per_s'] / 1e6:>15.3f}")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(bench_main(__doc__, bench, _report))
