"""Benchmarks of the generated C controller and simulator (medians, ratios from one run).

Run from the repository root::

    python benchmarks/bench_codegen.py          # full run, ~1 minute
    python benchmarks/bench_codegen.py --json   # the same figures as JSON

Figures (goals of issue 4 in brackets):

1. ns per controller call, generated C against the hand-written port in
   ``hand_controller.c`` (the floor) [<= 1.2x], and against the same CasADi
   Function called from Python;
2. robot-steps/s of ``cpf_fleet_run`` on ring graphs, n = 3, 100, 1000
   [>= 2.5 M/s at n = 1000];
3. the 200 s scenario of Section IV in C against scipy ``solve_ivp`` on the same
   model [>= 50x];
4. codegen + gcc time and code size for n = 3 and n = 1000 [<= 1 s, flat in n].

Every compilation uses ``gcc -std=c99 -O2`` (no ``-march=native``), as the
package's Makefile does.
"""

from __future__ import annotations

import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp
from timing import bench_main, median_time

from cpfkit.codegen.binding import load_library
from cpfkit.codegen.build import build_library
from cpfkit.codegen.package import generate_package, library_sources, write_package
from cpfkit.simulation.backends import casadi_fleet_rate
from cpfkit.simulation.scenario import default_scenario
from cpfkit.simulation.simulate import simulate
from cpfkit.symbolic.fleet import FleetData
from cpfkit.symbolic.robot import robot_functions

HERE = Path(__file__).resolve().parent
CFLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic"]


def _run(cmd: list[str], cwd: Path) -> str:
    return subprocess.run(cmd, cwd=cwd, check=True, capture_output=True, text=True).stdout


def _inputs(count: int, seed: int = 1) -> np.ndarray:
    rng = np.random.default_rng(seed)
    R = rng.uniform(1, 5, count)
    rows = np.column_stack([
        rng.uniform(-5, 5, (count, 2)), rng.uniform(-3, 3, count), rng.uniform(0.1, 1, count),
        rng.uniform(-1, 1, count), rng.uniform(0, 10, count),                 # state
        rng.uniform(-2, 2, (count, 2)), rng.uniform(-3, 3, count),
        rng.choice([-1.0, 0.0, 1.0], count) / R, R,                            # path
        np.tile([1.0, 0.8, 1.0, 2.0, 0.5, 2.0, 1.0], (count, 1)),              # gains
        np.tile([0.1, 0.0], (count, 1)), rng.uniform(-1, 1, count)])           # leader, lxi
    rows[rows[:, 9] == 0, 10] = 1.0  # lines: R = 1
    return rows


def bench_controller(work: Path, repeat: int) -> dict[str, float]:
    d = work / "ctrl"
    d.mkdir()
    write_package(library_sources("double"), d)
    for name in ("bench_main.c", "bench_util.h", "hand_controller.c", "hand_controller.h"):
        shutil.copy(HERE / name, d / name)
    _run(["gcc", *CFLAGS, "-o", "bench", "bench_main.c", "hand_controller.c", "cpf.c",
          "cpf_gen.c", "-lm"], d)
    rows = _inputs(2000)
    np.savetxt(d / "inputs.txt", rows, fmt="%.17g")
    count, worst = _run(["./bench", "check", "inputs.txt"], d).split()
    gen, hand = [], []
    for _ in range(repeat):
        g, h = (float(x) for x in _run(["./bench", "call", "inputs.txt"], d).split())
        gen.append(g)
        hand.append(h)
    f = robot_functions()["controller"]
    args = [np.append(rows[0, :6], rows[0, 5]), rows[0, 6:11], rows[0, 11:18], rows[0, 18:20],
            rows[0, 20]]  # tau = s on lines and circles
    calls = 2000
    py = median_time(lambda: [f(*args) for _ in range(calls)], repeat) / calls * 1e9
    g, h = statistics.median(gen), statistics.median(hand)
    return {"hand_vs_generated_max_rel_diff": float(worst), "inputs": int(count),
            "generated_ns": g, "hand_ns": h, "generated_over_hand": g / h,
            "casadi_python_ns": py, "casadi_python_over_generated": py / g}


def bench_fleet(work: Path, repeat: int) -> dict[str, float]:
    d = work / "ctrl"
    out = {}
    for n in (3, 100, 1000):
        steps = max(200, 2_000_000 // n)
        rates = [float(_run(["./bench", "fleet", str(n), str(steps)], d).split()[0])
                 for _ in range(repeat)]
        out[f"robot_steps_per_s_n{n}"] = statistics.median(rates)
    return out


def bench_paper(work: Path, repeat: int) -> dict[str, float]:
    scenario = default_scenario()
    fleet = scenario.fleet_data()
    lib = load_library(build_library("double", cache=work / "cache"), "double")

    def c_run():
        states = np.array(fleet.initial)
        lib.run(fleet, states, fleet.steps, np.empty((fleet.steps, fleet.n, 7)))
        return states

    c_run()
    sim_time = median_time(lambda: simulate(scenario, backend="c", cache=work / "cache"),
                            max(1, repeat // 2))
    rate = casadi_fleet_rate(fleet)

    def f(t, y):
        return np.asarray(rate(y.reshape(fleet.n, 7).T)).T.ravel()

    def scipy_run(rtol=1e-8, atol=1e-10, method="RK45"):
        return solve_ivp(f, (0.0, scenario.duration), fleet.initial.ravel(), method=method,
                         rtol=rtol, atol=atol)

    ref = scipy_run(1e-12, 1e-12, "DOP853").y[:, -1]
    c_err = float(np.max(np.abs(c_run().ravel() - ref)))
    # scipy at the loosest rtol whose final-state error is no worse than the C run's.
    for rtol in (1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11):
        sol = scipy_run(rtol, rtol * 1e-2)
        scipy_err = float(np.max(np.abs(sol.y[:, -1] - ref)))
        if scipy_err <= c_err:
            break
    # C runs interleaved with the scipy runs, so that a slow spell of the machine hits both.
    times, c_times = [], []
    for _ in range(max(1, repeat // 2)):
        c_times.append(median_time(c_run, repeat))
        t0 = time.perf_counter()
        scipy_run(rtol, rtol * 1e-2)
        times.append(time.perf_counter() - t0)
        c_times.append(median_time(c_run, repeat))
    scipy_time, c_time = statistics.median(times), statistics.median(c_times)
    return {"c_run_s": c_time, "c_simulate_s": sim_time, "scipy_rk45_s": scipy_time,
            "scipy_rtol": rtol, "scipy_nfev": int(sol.nfev),
            "scipy_over_c_run": scipy_time / c_time,
            "scipy_over_c_simulate": scipy_time / sim_time,
            "c_final_error": c_err, "scipy_final_error": scipy_err}


def _ring_fleet(n: int) -> FleetData:
    R = 2.0 + 0.01 * np.arange(n)
    return FleetData(paths=np.column_stack([np.zeros(n), -R, np.zeros(n), 1 / R, R]),
                     initial=np.column_stack([np.zeros(n), -R - 1, np.zeros((n, 1)),
                                              np.full(n, 0.2), np.zeros((n, 3))]),
                     gains=[1.0, 0.8, 1.0, 2.0, 0.5, 2.0, 1.0], leader=[0.1, 0.0],
                     neighbours=[[(i + 1) % n] for i in range(n)], dt=0.01, steps=20000)


def bench_codegen(work: Path, repeat: int) -> dict[str, float]:
    out: dict[str, float] = {}
    cold = ("import time\nfrom cpfkit.simulation.scenario import default_scenario\n"
            "from cpfkit.codegen.package import generate_package\nf = default_scenario()"
            ".fleet_data()\nt = time.perf_counter()\ngenerate_package(f)\n"
            "print(time.perf_counter() - t)\n")
    out["codegen_cold_s"] = statistics.median(
        float(_run([sys.executable, "-c", cold], work)) for _ in range(3))
    for n in (3, 1000):
        fleet = _ring_fleet(n)
        gen = median_time(lambda fleet=fleet: generate_package(fleet), repeat)
        d = work / f"gen{n}"
        d.mkdir()
        package = generate_package(fleet)
        write_package(package, d)
        sources = ["cpf_gen.c", "cpf.c", "cpf_scenario.c", "main.c"]

        def compile_all(d=d, sources=sources):
            _run(["gcc", *CFLAGS, "-o", "cpf_example", *sources, "-lm"], d)

        cc = median_time(compile_all, repeat)
        _run(["gcc", *CFLAGS, "-c", "cpf_gen.c", "cpf.c"], d)
        text = _run(["size", "cpf_gen.o", "cpf.o", "cpf_example"], d).splitlines()[1:]
        out[f"n{n}_codegen_s"] = gen
        out[f"n{n}_gcc_s"] = cc
        out[f"n{n}_codegen_plus_gcc_s"] = gen + cc
        out[f"n{n}_package_bytes"] = package.size
        out[f"n{n}_controller_text_bytes"] = sum(int(r.split()[0]) for r in text[:2])
        out[f"n{n}_example_text_bytes"] = int(text[2].split()[0])
    return out


def _report(r: dict[str, dict[str, float]]) -> str:
    c, f, p, g = r["controller"], r["fleet"], r["paper"], r["codegen"]
    lines = [
        "cpfkit C benchmarks (medians; gcc -O2)",
        f"controller call: generated {c['generated_ns']:.1f} ns, hand-written "
        f"{c['hand_ns']:.1f} ns -> {c['generated_over_hand']:.2f}x [goal <= 1.2x]; "
        f"(hand port agrees to {c['hand_vs_generated_max_rel_diff']:.1e} on "
        f"{c['inputs']} inputs)",
        f"CasADi Function from Python: {c['casadi_python_ns'] / 1000:.1f} us -> "
        f"{c['casadi_python_over_generated']:.0f}x the generated C",
        "fleet RK4 (ring): " + ", ".join(
            f"n={n}: {f[f'robot_steps_per_s_n{n}'] / 1e6:.2f} M robot-steps/s"
            for n in (3, 100, 1000)) + " [goal >= 2.5 M/s at n=1000]",
        f"paper 200 s: C run {p['c_run_s'] * 1e3:.1f} ms (simulate() with outputs "
        f"{p['c_simulate_s'] * 1e3:.0f} ms), scipy RK45 rtol {p['scipy_rtol']:.0e} (as "
        f"accurate as C) {p['scipy_rk45_s']:.2f} s ({p['scipy_nfev']} RHS calls) -> "
        f"{p['scipy_over_c_run']:.0f}x "
        f"({p['scipy_over_c_simulate']:.0f}x incl. outputs) [goal >= 50x]; final-state "
        f"error vs DOP853 1e-12: C {p['c_final_error']:.1e}, scipy {p['scipy_final_error']:.1e}",
        f"codegen cold (new process, builds the CasADi graphs): {g['codegen_cold_s']:.2f} s",
    ]
    for n in (3, 1000):
        lines.append(
            f"n={n}: codegen {g[f'n{n}_codegen_s']:.3f} s + gcc {g[f'n{n}_gcc_s']:.3f} s = "
            f"{g[f'n{n}_codegen_plus_gcc_s']:.3f} s [goal <= 1 s]; package "
            f"{g[f'n{n}_package_bytes'] / 1024:.0f} KiB, controller .text "
            f"{g[f'n{n}_controller_text_bytes'] / 1024:.1f} KiB, example .text "
            f"{g[f'n{n}_example_text_bytes'] / 1024:.1f} KiB")
    return "\n".join(lines)


def bench_all(work: Path, repeat: int) -> dict[str, dict[str, float]]:
    return {"controller": bench_controller(work, repeat), "fleet": bench_fleet(work, repeat),
            "paper": bench_paper(work, repeat), "codegen": bench_codegen(work, repeat)}


if __name__ == "__main__":
    sys.exit(bench_main(__doc__, bench_all, _report))
