"""The generated C of the smooth-sigma law: its text, its build, and its numbers.

The compiled controller (double and float) is compared with the CasADi
``law_function`` of the same law, evaluated at the errors and force the C
itself reports. Metric, as claim N1: ``|c - ref| / max(1, |ref|, |v y_e|)``
(phi and N hold the term ``v y_e Delta``, which cancels against the others far
from the path, so no evaluation can be closer than ``eps |v y_e|`` there).
"""

from __future__ import annotations

import ctypes
import re
import subprocess

import numpy as np
import pytest

from cpfkit.codegen.binding import load_library
from cpfkit.codegen.build import build_library
from cpfkit.codegen.package import generate_package, library_sources, write_package
from cpfkit.errors import CodegenError, GainsError
from cpfkit.simulation.scenario import default_scenario, parse_scenario
from cpfkit.simulation.simulate import simulate
from cpfkit.symbolic.control_law import PathFollowingLaw, SmoothSigmaLaw, law_label
from cpfkit.symbolic.functions import evaluate, law_function

SMOOTH = SmoothSigmaLaw(0.05)
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]
SOURCES = ["cpf_gen.c", "cpf.c", "cpf_scenario.c", "main.c"]
#: Bounds of the metric above (the float bound is that of tests/test_codegen_compiled.py).
DOUBLE_BOUND = 1e-12
FLOAT_BOUND = 1e-3
#: |y_e| that the special rows use; the float build stops at 1e30 (float max is 3.4e38).
HUGE = {"double": 1e300, "float": 1e30}

#: Edge cases at t = 0 with the smooth sigma: robot 1 at rest on its line (v = 0,
#: y_e = 0), robot 2 on a cw circle 20 m away heading away from it, robot 3 crossing
#: its line.
EDGE = {
    "leader": {"speed": 0.5},
    "gains": {"sigma": "smooth", "delta": 0.05},
    "graph": {"edges": [[1, 2], [2, 3], [3, 1]]},
    "robots": [
        {"path": {"type": "line", "point": [0.0, 0.0], "heading": 0.0},
         "initial": {"x": 0.0, "y": 0.0, "psi": 0.0, "v": 0.0}},
        {"path": {"type": "circle", "center": [0.0, 0.0], "radius": 3.0, "direction": "cw"},
         "initial": {"x": 0.0, "y": -20.0, "psi": 3.0, "v": 1.0}},
        {"path": {"type": "line", "point": [0.0, 5.0], "heading": 0.0},
         "initial": {"x": 0.0, "y": 4.7, "psi": 0.6, "v": 1.0}},
    ],
    "simulation": {"dt": 0.01, "duration": 10.0},
}


@pytest.fixture(scope="module")
def libs(build_cache):
    return {p: load_library(build_library(p, cache=build_cache, law=SMOOTH), p)
            for p in ("double", "float")}


def _inputs(precision: str, seed: int = 11, count: int = 4000) -> dict[str, np.ndarray]:
    """Controller inputs on lines (y_e = y - y0 exactly) and circles, with special y_e."""
    rng = np.random.default_rng(seed)
    state = np.column_stack([rng.uniform(-10, 10, count), np.zeros(count),
                             rng.uniform(-4, 4, count), rng.uniform(-2, 2, count),
                             rng.uniform(-3, 3, count), rng.uniform(-20, 20, count)])
    state[::9, 3] = 0.0  # v = 0
    special = np.array([0.0, 1e-12, -1e-12, 1e-300, HUGE[precision], -HUGE[precision],
                        0.05, -0.05])
    k = np.arange(count)
    y_e = np.where(k % 4 == 0, special[k // 4 % special.size],
                   np.where(k % 4 == 1, rng.uniform(-3, 3, count),
                            rng.choice([-1, 1], count) * 10.0 ** rng.uniform(-6, 6, count)))
    is_line = k % 5 != 4
    radius = rng.uniform(1, 10, count)
    kappa = np.where(is_line, 0.0, rng.choice([-1, 1], count) / radius)
    path = np.column_stack([np.zeros(count), np.where(k % 4 == 0, 0.0, rng.uniform(-5, 5, count)),
                            np.where(is_line, 0.0, rng.uniform(-3, 3, count)), kappa,
                            np.where(is_line, 1.0, radius)])
    state[:, 1] = np.where(is_line, path[:, 1] + y_e, rng.uniform(-10, 10, count))
    gains = np.column_stack([rng.uniform(0.1, 5, count), rng.uniform(0.05, 1, count),
                             rng.uniform(0.1, 5, count), rng.uniform(0.1, 5, count),
                             rng.uniform(0.1, 2, count), rng.uniform(0.1, 5, count),
                             rng.uniform(0.1, 5, count)])
    gains[::7, 1] = 1.0  # k2 = 1
    out = {"state": state, "path": path, "gains": gains,
           "leader": np.column_stack([rng.uniform(-1, 1, count), rng.uniform(-1, 1, count)]),
           "lxi": rng.uniform(-5, 5, count)}
    if precision == "float":  # the float build sees float inputs
        out = {k: v.astype(np.float32).astype(np.float64) for k, v in out.items()}
    return out


def _c_controller(lib, inputs: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    count = inputs["lxi"].size
    control, diag = np.empty((count, 3)), np.empty((count, 5))
    ctrl, dg = lib.Control(), lib.Diagnostics()
    by = ctypes.byref
    for k in range(count):
        rc = lib.lib.cpf_controller(by(lib.State(*inputs["state"][k])),
                                    by(lib.Path(*inputs["path"][k])),
                                    by(lib.Gains(*inputs["gains"][k])),
                                    by(lib.Leader(*inputs["leader"][k])),
                                    float(inputs["lxi"][k]), by(ctrl), by(dg))
        assert rc == 0
        control[k] = [ctrl.F, ctrl.N, ctrl.s_dot]
        diag[k] = [getattr(dg, f) for f, _ in dg._fields_]
    return control, diag


def _law_reference(law, inputs, control, diag) -> dict[str, np.ndarray]:
    """``law_function(law)`` at the errors (x_e, y_e, psi_e) and force F the C reported."""
    state, path, gains = inputs["state"], inputs["path"], inputs["gains"]
    return evaluate(law_function(law), x_e=diag[:, 0], y_e=diag[:, 1], psi_e=diag[:, 2],
                    v=state[:, 3], r=state[:, 4], s=state[:, 5], F=control[:, 0],
                    c_c=path[:, 3], k1=gains[:, 0], k2=gains[:, 1], k3=gains[:, 2],
                    k4=gains[:, 3], eps0=gains[:, 4])


def _worst(c: np.ndarray, ref: np.ndarray, scale: np.ndarray) -> float:
    return float(np.max(np.abs(c - ref) / np.maximum.reduce([np.ones_like(ref), np.abs(ref),
                                                             scale])))


@pytest.mark.parametrize("precision", ["double", "float"])
def test_compiled_smooth_law_matches_law_function(libs, precision):
    inputs = _inputs(precision)
    control, diag = _c_controller(libs[precision], inputs)
    y_e = diag[:, 1]
    assert np.sum(y_e == 0.0) >= 100
    assert np.sum(np.isclose(np.abs(y_e), 1e-12, rtol=1e-6, atol=0)) >= 100
    assert np.sum(np.abs(y_e) >= HUGE[precision] * (1 - 1e-6)) >= 100
    assert np.all(np.isfinite(control)) and np.all(np.isfinite(diag))
    ref = _law_reference(SMOOTH, inputs, control, diag)
    assert all(np.all(np.isfinite(v)) for v in ref.values())
    scale = np.abs(inputs["state"][:, 3] * y_e)
    worst = {"N": _worst(control[:, 1], ref["N"], scale),
             "s_dot": _worst(control[:, 2], ref["s_dot"], scale)}
    print(f"{precision} C of the smooth law vs law_function, worst scaled error:", worst)
    bound = DOUBLE_BOUND if precision == "double" else FLOAT_BOUND
    assert max(worst.values()) <= bound, worst
    if precision == "float":
        assert worst["N"] > 1e-9  # it really is float arithmetic


def test_comparison_detects_the_other_law(libs):
    """Mutation: the smooth C is not the paper's law near the path."""
    inputs = _inputs("double", count=400)
    control, diag = _c_controller(libs["double"], inputs)
    near = (np.abs(diag[:, 1]) > 1e-3) & (np.abs(diag[:, 1]) < 0.5)
    ref = _law_reference(PathFollowingLaw(), inputs, control, diag)
    assert _worst(control[near, 1], ref["N"][near], np.zeros(near.sum())) > 1e-2


def test_smooth_torque_of_the_c_is_continuous_at_y_e_0(libs):
    for precision, lib in libs.items():
        n = []
        for y in (-1e-12, 0.0, 1e-12):
            inputs = {"state": np.array([[0.0, y, 0.3, 1.0, 0.0, 0.0]]),
                      "path": np.array([[0.0, 0.0, 0.0, 0.0, 1.0]]),
                      "gains": np.array([[1.0, 0.8, 1.0, 2.0, 0.5, 2.0, 1.0]]),
                      "leader": np.array([[1.0, 0.0]]), "lxi": np.zeros(1)}
            n.append(_c_controller(lib, inputs)[0][0, 1])
        assert np.ptp(n) < (1e-9 if precision == "double" else 1e-5), (precision, n)


# ------------------------------------------------------------------------------ the text
def test_the_package_names_the_law_and_is_deterministic():
    scenario = default_scenario().with_law("smooth", 0.05)
    a, b = generate_package(scenario), generate_package(scenario.fleet_data())
    assert a.files == b.files and a.input_hash == b.input_hash and a.law == SMOOTH
    label = law_label(SMOOTH)
    for name, text in a.files.items():
        assert f"Law: {label}." in text.split("\n\n", 1)[0], name
    config = a.files["cpf_config.h"]
    assert '#define CPF_SIGMA "smooth"' in config and "#define CPF_SIGMA_SMOOTH 1" in config
    assert "#define CPF_SIGMA_DELTA 0.05\n" in config
    assert "sigma smooth, delta 0.05; inputs sha256" in config
    paper = generate_package(default_scenario())
    assert '#define CPF_SIGMA "paper"' in paper.files["cpf_config.h"]
    assert "CPF_SIGMA_DELTA" not in paper.files["cpf_config.h"]
    hashes = {paper.input_hash, a.input_hash,
              generate_package(default_scenario().with_law("smooth", 0.1)).input_hash,
              generate_package(default_scenario(), law=SMOOTH).input_hash}
    assert len(hashes) == 3  # law= gives the package of the scenario with that law
    assert generate_package(default_scenario(), law=SMOOTH).files == a.files


def test_library_sources_are_cached_per_law():
    assert library_sources("float", SMOOTH) is library_sources("float", SmoothSigmaLaw(0.05))
    assert library_sources("double", SMOOTH).files != library_sources("double").files
    assert library_sources().law == PathFollowingLaw()


def test_bad_law_arguments():
    with pytest.raises(CodegenError, match="law must be a PathFollowingLaw, got 'smooth'"):
        library_sources("double", "smooth")  # type: ignore[arg-type]
    with pytest.raises(GainsError, match=r"gains.delta must be < gains.eps0 = 0.5 .*got 0.6"):
        generate_package(default_scenario(), law=SmoothSigmaLaw(0.6))


def test_float_source_uses_float_functions_only():
    body = re.sub(r"/\*.*?\*/", "", library_sources("float", SMOOTH).files["cpf_gen.c"],
                  flags=re.S)
    assert re.search(r"(?<![\w.])hypotf\s*\(", body)
    assert not re.search(r"(?<![\w.])(sin|cos|atan2|sqrt|ceil|fabs|hypot)\s*\(", body)
    assert not re.search(r"(?<![\w.])\d+\.\d*(?:e[+-]?\d+)?(?![\w.f])", body)
    double = library_sources("double", SMOOTH).files["cpf_gen.c"]
    assert re.search(r"(?<![\w.])hypot\s*\(", double)


@pytest.mark.parametrize("precision", ["double", "float"])
def test_strict_build_and_only_libm(tmp_path, precision):
    write_package(library_sources(precision, SMOOTH), tmp_path)
    flags = ["gcc", *STRICT, "-O2", "-Wdouble-promotion", "-Wfloat-conversion", "-c"]
    if precision == "float":
        flags.append("-Wconversion")
    subprocess.run([*flags, "cpf_gen.c", "cpf.c"], cwd=tmp_path, check=True, capture_output=True)
    objects = [str(tmp_path / "cpf_gen.o"), str(tmp_path / "cpf.o")]

    def symbols(*flags: str) -> set[str]:
        text = subprocess.run(["nm", *flags, *objects], check=True, capture_output=True,
                              text=True).stdout
        return {line.split()[-1] for line in text.splitlines()
                if line.strip() and ":" not in line}

    defined = symbols("-g", "--defined-only")
    assert defined and all(name.startswith("cpf_") for name in defined), sorted(defined)
    undefined = symbols("-u") - defined - {"_GLOBAL_OFFSET_TABLE_"}
    math_names = {"sin", "cos", "sincos", "atan2", "sqrt", "ceil", "fabs", "hypot"}
    if precision == "float":
        math_names = {f + "f" for f in math_names}
    assert undefined <= math_names | {"memcpy", "memset"}, sorted(undefined - math_names)
    assert ("hypotf" if precision == "float" else "hypot") in undefined


def test_cpf_version_names_the_law(libs):
    for lib in libs.values():
        assert "sigma smooth, delta 0.05" in lib.lib.cpf_version().decode()


# ------------------------------------------------------------------------------ the package
@pytest.mark.parametrize("precision", ["double", "float"])
def test_smooth_example_raises_no_trapped_fp_exception(tmp_path, precision):
    scenario = parse_scenario(EDGE, name="edge-smooth")
    write_package(generate_package(scenario, precision), tmp_path)
    subprocess.run(["gcc", *STRICT, "-O2", "-D_GNU_SOURCE", "-DCPF_TRAP_FE", "-o", "example",
                    *SOURCES, "-lm"], cwd=tmp_path, check=True, capture_output=True)
    run = subprocess.run(["./example", "out.csv"], cwd=tmp_path, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr  # SIGFPE would give -8
    data = np.loadtxt(tmp_path / "out.csv", delimiter=",", skiprows=1)
    assert data.shape[0] == scenario.steps + 1 and np.all(np.isfinite(data))


def test_smooth_example_main_equals_the_c_backend(tmp_path, build_cache):
    scenario = parse_scenario(EDGE, name="edge-smooth").with_time(duration=3.0)
    (tmp_path / "pkg").mkdir()
    write_package(generate_package(scenario), tmp_path / "pkg")
    subprocess.run(["make"], cwd=tmp_path / "pkg", check=True, capture_output=True)
    subprocess.run(["./cpf_example", "out.csv"], cwd=tmp_path / "pkg", check=True,
                   capture_output=True)
    data = np.loadtxt(tmp_path / "pkg" / "out.csv", delimiter=",", skiprows=1)
    result = simulate(scenario, backend="c", cache=build_cache)
    np.testing.assert_array_equal(data, result.table()[1])


@pytest.mark.parametrize("precision", ["double", "float"])
def test_the_c_refuses_an_eps0_at_or_below_the_baked_delta(libs, precision):
    """delta is baked in at codegen, eps0 is a runtime gain: 0 < delta < eps0 is checked in C."""
    lib = libs[precision]
    by = ctypes.byref
    st, pa = lib.State(0.0, -1.0, 0.2, 1.0, 0.0, 0.0), lib.Path(0, 0, 0, 0, 1)
    le = lib.Leader(0.1, 0)
    ctrl = lib.Control()
    assert SMOOTH.width == 0.05
    for eps0, rc in ((0.5, 0), (0.05, 1), (0.01, 1)):
        gains = lib.Gains(1.0, 1.0, 1.0, 2.0, eps0, 2.0, 1.0)
        assert lib.lib.cpf_controller(by(st), by(pa), by(gains), by(le), 0.0, by(ctrl), None) == rc
