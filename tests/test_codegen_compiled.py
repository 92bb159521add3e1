"""The generated C, compiled and run, against the CasADi Functions it came from.

Metric: for each output, ``rel = |c - ref| / max(1, |ref|)`` (relative for
values above 1, absolute below: the inputs are O(1) SI quantities, so 1 is the
scale below which a relative difference means nothing). The double build must
agree to ``rel <= 1e-12`` on >= 10,000 random inputs, including exact
``y_e = 0``, exact ``psi_e = sigma``, ``v = 0`` and huge ``|y_e|``.
"""

from __future__ import annotations

import ctypes
import math
import re
import subprocess

import casadi as ca
import numpy as np
import pytest

from cpfkit.codegen.binding import load_library
from cpfkit.codegen.build import build_library
from cpfkit.codegen.check_cases import BOUNDS
from cpfkit.codegen.package import library_sources, write_package
from cpfkit.symbolic.functions import controller_function, evaluate
from cpfkit.symbolic.robot import robot_functions

#: Bound on ``rel`` of the float build's controller, RHS and xi (measured max 3.1e-4,
#: 99 % quantile 1.1e-5 on the inputs below), the one the board firmware checks.
FLOAT_BOUND = BOUNDS["float"]
#: Bound on the 99th percentile of ``rel`` of the float RK4 step (measured 7.8e-5; its
#: max, 1.1, is at eps0 = 0.09, k3 = 5 with h = 0.2, a step that blows up: y_e goes from
#: -10 to 8 between stages and r to 2.5e5, so any rounding is amplified; next worst 1.8e-2).
FLOAT_RK4_Q99 = 1e-3
DOUBLE_BOUND = BOUNDS["double"]


@pytest.fixture(scope="session")
def lib_double(build_cache):
    return load_library(build_library("double", cache=build_cache), "double")


@pytest.fixture(scope="session")
def lib_float(build_cache):
    return load_library(build_library("float", cache=build_cache), "float")


def random_inputs(seed: int = 7, count: int = 12_000) -> dict[str, np.ndarray]:
    """Random controller inputs, with exact special cases in the last rows."""
    rng = np.random.default_rng(seed)
    state = np.column_stack([rng.uniform(-10, 10, count), rng.uniform(-10, 10, count),
                             rng.uniform(-10, 10, count), rng.uniform(-2, 2, count),
                             rng.uniform(-3, 3, count), rng.uniform(-20, 20, count)])
    state = np.column_stack([state, state[:, 5]])  # tau = s on lines and circles
    radius = rng.uniform(0.5, 10, count)
    kind = rng.integers(0, 3, count)  # 0 line, 1 ccw circle, 2 cw circle
    kappa = np.where(kind == 0, 0.0, np.where(kind == 1, 1.0, -1.0) / radius)
    R = np.where(kind == 0, 1.0, radius)
    path = np.column_stack([rng.uniform(-5, 5, count), rng.uniform(-5, 5, count),
                            rng.uniform(-math.pi, math.pi, count), kappa, R])
    gains = np.column_stack([rng.uniform(0.1, 5, count), rng.uniform(0.05, 1, count),
                             rng.uniform(0.1, 5, count), rng.uniform(0.1, 5, count),
                             rng.uniform(0.05, 2, count), rng.uniform(0.1, 5, count),
                             rng.uniform(0.1, 5, count)])
    gains[::7, 1] = 1.0  # k2 = 1, the edge of its range
    leader = np.column_stack([rng.uniform(-1, 1, count), rng.uniform(-1, 1, count)])
    lxi = rng.uniform(-5, 5, count)
    state[::11, 3] = 0.0  # v = 0: sign(0) = 0
    # Special rows on the line y = y0, heading 0 (so y_e = y - y0 and psi_e = psi exactly).
    m = 3000
    sl = slice(count - m, count)
    path[sl, 2] = 0.0
    path[sl, 3] = 0.0
    path[sl, 4] = 1.0
    q = np.arange(m)
    y_e = np.where(q % 3 == 0, 0.0,
                   np.where(q % 3 == 1, rng.uniform(-3, 3, m),
                            rng.choice([-1, 1], m) * 10.0 ** rng.uniform(3, 12, m)))
    state[sl, 1] = path[sl, 1] + y_e
    y_e = state[sl, 1] - path[sl, 1]  # exactly what the frame errors compute
    sig = evaluate(controller_function(), x=state[sl, 0], y=state[sl, 1], psi=0.0,
                   v=state[sl, 3], r=0.0, s=state[sl, 5], x0=path[sl, 0], y0=path[sl, 1],
                   h0=0.0, kappa=0.0, F=0.0, k1=gains[sl, 0], k2=gains[sl, 1],
                   k3=gains[sl, 2], k4=gains[sl, 3], eps0=gains[sl, 4])["sigma"]
    state[sl, 2] = np.where(q % 2 == 0, sig, state[sl, 2])  # psi_e = sigma exactly
    return {"state": state, "path": path, "gains": gains, "leader": leader, "lxi": lxi,
            "h": rng.uniform(1e-3, 0.2, count)}


def reference(inputs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The CasADi Functions evaluated column-wise (double)."""
    f = robot_functions()
    count = inputs["lxi"].size
    args = [inputs[k].T for k in ("state", "path", "gains", "leader")] + [inputs["lxi"][None]]
    control, diag = f["controller"].map(count)(*args)
    rate = f["rhs"].map(count)(*args)
    nxt = f["rk4"].map(count)(*args, inputs["h"][None])
    xi = f["xi"].map(count)(*args[:2])
    return {"control": np.asarray(control).T, "diagnostics": np.asarray(diag).T,
            "rate": np.asarray(rate).T, "next": np.asarray(nxt).T, "xi": np.asarray(xi).T}


def c_outputs(lib, inputs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The compiled API called once per input row through ctypes."""
    count = inputs["lxi"].size
    out = {"control": np.empty((count, 3)), "diagnostics": np.empty((count, 5)),
           "rate": np.empty((count, 7)), "next": np.empty((count, 7)), "xi": np.empty((count, 1))}
    ctrl, diag, rate, nxt = lib.Control(), lib.Diagnostics(), lib.State(), lib.State()
    by = ctypes.byref
    for k in range(count):
        st = lib.State(*inputs["state"][k])
        pa = lib.Path(*inputs["path"][k])
        ga = lib.Gains(*inputs["gains"][k])
        le = lib.Leader(*inputs["leader"][k])
        lxi = float(inputs["lxi"][k])
        assert lib.lib.cpf_controller(by(st), by(pa), by(ga), by(le), lxi, by(ctrl), by(diag)) == 0
        assert lib.lib.cpf_rhs(by(st), by(pa), by(ga), by(le), lxi, by(rate)) == 0
        assert lib.lib.cpf_rk4_step(by(st), by(pa), by(ga), by(le), lxi,
                                    float(inputs["h"][k]), by(nxt)) == 0
        out["control"][k] = [ctrl.F, ctrl.N, ctrl.s_dot]
        out["diagnostics"][k] = [getattr(diag, f) for f, _ in diag._fields_]
        out["rate"][k] = [getattr(rate, f) for f, _ in rate._fields_]
        out["next"][k] = [getattr(nxt, f) for f, _ in nxt._fields_]
        out["xi"][k] = lib.lib.cpf_xi(by(st), by(pa))
    return out


def rel_diff(c: np.ndarray, ref: np.ndarray) -> np.ndarray:
    return np.abs(c - ref) / np.maximum(1.0, np.abs(ref))


@pytest.fixture(scope="session")
def inputs():
    return random_inputs()


def test_inputs_cover_the_edge_cases(inputs):
    diag = reference(inputs)["diagnostics"]
    y_e, psi_e = diag[:, 1], diag[:, 2]
    sig = evaluate(controller_function(), **{n: v for n, v in zip(
        ("x", "y", "psi", "v", "r", "s"), inputs["state"][:, :6].T, strict=True)},
        **{n: v for n, v in zip(("x0", "y0", "h0", "kappa"), inputs["path"][:, :4].T,
                                strict=True)},
        F=0.0, **{n: v for n, v in zip(("k1", "k2", "k3", "k4", "eps0"),
                                       inputs["gains"][:, :5].T, strict=True)})["sigma"]
    assert inputs["lxi"].size >= 10_000
    assert np.sum(y_e == 0.0) >= 500
    assert np.sum((psi_e == sig) & (y_e != 0)) >= 500
    assert np.sum(inputs["state"][:, 3] == 0.0) >= 500
    assert np.sum(np.abs(y_e) > 1e6) >= 300
    # Both branches of the smooth sinc (CasADi if_else, see casadi#2939) in Delta and p(s):
    for h in ((psi_e - sig) / 2, inputs["path"][:, 3] * inputs["state"][:, 5] / 2):
        assert np.sum(np.abs(h) < 0.05) >= 500 and np.sum(np.abs(h) >= 0.05) >= 500


def test_double_c_matches_casadi(lib_double, inputs):
    ref = reference(inputs)
    out = c_outputs(lib_double, inputs)
    worst = {}
    for key in ref:
        assert np.all(np.isfinite(out[key])), key
        assert np.all(np.isfinite(ref[key])), key
        worst[key] = float(rel_diff(out[key], ref[key]).max())
    print("double C vs CasADi, max rel per output:", worst)
    assert max(worst.values()) <= DOUBLE_BOUND, worst


def test_double_comparison_detects_a_wrong_input(lib_double, inputs):
    """Mutation: swapping two gains in the C call must break the 1e-12 agreement."""
    small = {k: v[:200].copy() for k, v in inputs.items()}
    ref = reference(small)
    small["gains"][:, [0, 3]] = small["gains"][:, [3, 0]]
    out = c_outputs(lib_double, small)
    assert rel_diff(out["control"], ref["control"]).max() > 1e-3


def test_float_build_error_is_bounded(lib_float, inputs):
    """float build against CasADi (double) at the same float-rounded inputs."""
    rounded = {k: v.astype(np.float32).astype(np.float64) for k, v in inputs.items()}
    keep = np.all(np.abs(rounded["state"]) < 1e6, axis=1)  # float range of a real robot
    rounded = {k: v[keep][:4000] for k, v in rounded.items()}
    ref = reference(rounded)
    out = c_outputs(lib_float, rounded)
    rows = {key: rel_diff(out[key], ref[key]).max(axis=1) for key in ref}
    worst = {key: float(r.max()) for key, r in rows.items()}
    q99 = {key: float(np.quantile(r, 0.99)) for key, r in rows.items()}
    print("float C vs CasADi, max rel:", worst, "99% rel:", q99)
    for key in ref:
        assert np.all(np.isfinite(out[key])), key
    assert max(worst[k] for k in ("control", "diagnostics", "rate", "xi")) <= FLOAT_BOUND, worst
    assert q99["next"] <= FLOAT_RK4_Q99, q99
    assert worst["control"] > 1e-9  # it really is float arithmetic


def test_float_fleet_tracks_the_double_fleet(lib_double, lib_float):
    """The default scenario (200 s) in float against double, both in C."""
    from cpfkit.simulation.scenario import default_scenario

    fleet = default_scenario().fleet_data()
    traj = {}
    for lib in (lib_double, lib_float):
        states = np.array(fleet.initial, dtype=lib.dtype)
        out = np.empty((fleet.steps, fleet.n, 7), dtype=lib.dtype)
        lib.run(fleet, states, fleet.steps, out)
        traj[lib.precision] = out.astype(float)
    diff = np.abs(traj["float"] - traj["double"])
    print("float vs double fleet, max |diff| of x, y, psi, v, r, s, tau:", diff.max(axis=(0, 1)))
    assert np.all(np.isfinite(traj["float"]))
    assert diff[:, :, :2].max() <= 5e-3  # positions [m] over 200 s


@pytest.fixture(scope="session")
def objects(tmp_path_factory):
    """Object files of both precisions, compiled with the strictest flags."""
    out = {}
    for precision in ("double", "float"):
        d = tmp_path_factory.mktemp(f"obj-{precision}")
        write_package(library_sources(precision), d)
        flags = ["gcc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic",
                 "-Wdouble-promotion", "-Wfloat-conversion", "-c"]
        if precision == "float":
            flags.append("-Wconversion")
        subprocess.run([*flags, "cpf_gen.c", "cpf.c"], cwd=d, check=True, capture_output=True)
        out[precision] = [d / "cpf_gen.o", d / "cpf.o"]
    return out


def _symbols(paths, *flags):
    text = subprocess.run(["nm", *flags, *map(str, paths)], check=True, capture_output=True,
                          text=True).stdout
    return {line.split()[-1] for line in text.splitlines() if line.strip() and ":" not in line}


DOUBLE_MATH = {"sin", "cos", "sincos", "atan2", "sqrt", "ceil", "fabs"}
FLOAT_MATH = {f + "f" for f in DOUBLE_MATH}


@pytest.mark.parametrize("precision", ["double", "float"])
def test_exported_symbols_are_prefixed(objects, precision):
    defined = _symbols(objects[precision], "-g", "--defined-only")
    assert defined, "no symbols found"
    assert all(s.startswith("cpf_") for s in defined), sorted(defined)


@pytest.mark.parametrize("precision", ["double", "float"])
def test_no_heap_and_only_libm(objects, precision):
    undefined = (_symbols(objects[precision], "-u")
                 - _symbols(objects[precision], "-g", "--defined-only")
                 - {"_GLOBAL_OFFSET_TABLE_"})
    allowed = (FLOAT_MATH if precision == "float" else DOUBLE_MATH) | {"memcpy", "memset"}
    assert not undefined & {"malloc", "calloc", "realloc", "free", "alloca"}
    assert undefined <= allowed, sorted(undefined - allowed)
    if precision == "float":
        assert {"atan2f", "sqrtf"} <= undefined
        assert undefined & {"sinf", "cosf", "sincosf"}  # gcc may pair sin and cos
        assert not undefined & DOUBLE_MATH  # no double maths function is called


def test_float_source_has_no_double_literals_or_calls():
    code = library_sources("float").files["cpf_gen.c"]
    body = re.sub(r"/\*.*?\*/", "", code, flags=re.S)
    assert not re.search(r"(?<![\w.])(sin|cos|atan2|sqrt|ceil|fabs)\s*\(", body)
    assert not re.search(r"(?<![\w.])\d+\.\d*(?:e[+-]?\d+)?(?![\w.f])", body)
    assert "casadi_real float" in body


def test_trap_and_sanitizer_harness_can_fail(tmp_path):
    """Mutation of the harness: a division by zero must be caught by both checks."""
    src = tmp_path / "bad.c"
    src.write_text("#include <fenv.h>\n#include <stdio.h>\nint main(int c, char **v) {\n"
                   "  volatile double z = c - 1; (void)v;\n"
                   "  feenableexcept(FE_DIVBYZERO);\n  printf(\"%g\\n\", 1.0 / z);\n"
                   "  return 0;\n}\n")
    subprocess.run(["gcc", "-std=c99", "-D_GNU_SOURCE", "-o", str(tmp_path / "bad"), str(src),
                    "-lm"], check=True, capture_output=True)
    assert subprocess.run([str(tmp_path / "bad")], capture_output=True).returncode != 0
    ub = tmp_path / "ub.c"
    ub.write_text("#include <stdio.h>\nint main(int c, char **v) {\n  int a[2] = {0, 1};\n"
                  "  (void)v; printf(\"%d\\n\", a[c + 5]);\n  return 0;\n}\n")
    subprocess.run(["gcc", "-std=c99", "-g", "-fsanitize=address,undefined",
                    "-fno-sanitize-recover=all", "-o", str(tmp_path / "ub"), str(ub)],
                   check=True, capture_output=True)
    run = subprocess.run([str(tmp_path / "ub")], capture_output=True, text=True)
    assert run.returncode != 0 and "runtime error" in run.stderr


def test_fleet_check_rejects_bad_neighbours(lib_double):
    paths = (lib_double.Path * 2)()
    start = (ctypes.c_int * 3)(0, 1, 2)
    nbr = (ctypes.c_int * 2)(1, 2)  # 2 is out of range for n = 2
    gains = lib_double.Gains(1.0, 0.8, 1.0, 2.0, 0.5, 2.0, 1.0)
    fleet = lib_double.Fleet(2, paths, start, nbr, gains, lib_double.Leader())
    assert lib_double.lib.cpf_fleet_check(ctypes.byref(fleet)) == 1
    nbr[1] = 0
    assert lib_double.lib.cpf_fleet_check(ctypes.byref(fleet)) == 0
    fleet.gains.k2 = 1.5  # outside 0 < k2 <= 1
    assert lib_double.lib.cpf_fleet_check(ctypes.byref(fleet)) == 1
    xs = (ctypes.c_double * 2)(1.0, 4.0)
    assert lib_double.lib.cpf_laplacian_row(3.0, xs, 2) == pytest.approx(1.0)


def test_null_pointer_is_an_error(lib_double):
    st, pa, ga, le = lib_double.State(), lib_double.Path(), lib_double.Gains(), lib_double.Leader()
    by = ctypes.byref
    assert lib_double.lib.cpf_controller(by(st), by(pa), by(ga), by(le), 0.0, None, None) == 1
    assert ca.__version__ in lib_double.lib.cpf_version().decode()


@pytest.mark.parametrize(("field", "value"), [
    ("k2", 1.5), ("k2", 0.0), ("k1", 0.0), ("eps0", -0.5), ("b", float("nan")),
    ("k4", float("inf")),
])
def test_gains_outside_the_domain_are_refused_and_nothing_is_written(lib_double, field, value):
    """Outside the domain the law would take square roots of negative numbers (NaN)."""
    by = ctypes.byref
    st = lib_double.State(0.0, -1.0, 0.2, 1.0, 0.0, 0.0)
    pa = lib_double.Path(0.0, 0.0, 0.0, 0.0, 1.0)
    good = dict(k1=1.0, k2=0.8, k3=1.0, k4=2.0, eps0=0.5, a=2.0, b=1.0)
    ctrl, rate = lib_double.Control(7.0, 7.0, 7.0), lib_double.State()
    le = lib_double.Leader(0.1, 0.0)
    assert lib_double.lib.cpf_controller(by(st), by(pa), by(lib_double.Gains(**good)), by(le),
                                         0.0, by(ctrl), None) == 0
    bad = lib_double.Gains(**{**good, field: value})
    ctrl = lib_double.Control(7.0, 7.0, 7.0)
    assert lib_double.lib.cpf_controller(by(st), by(pa), by(bad), by(le), 0.0, by(ctrl),
                                         None) == 1
    assert (ctrl.F, ctrl.N, ctrl.s_dot) == (7.0, 7.0, 7.0)
    assert lib_double.lib.cpf_rhs(by(st), by(pa), by(bad), by(le), 0.0, by(rate)) == 1
