"""Code generation as text: determinism, provenance, float rewriting, robot Functions."""

from __future__ import annotations

import math
import re

import casadi as ca
import numpy as np
import pytest

from cpfkit import __version__
from cpfkit.codegen.package import (
    _floatify,
    _mark_parameters_used,
    _require_pointers,
    generate_package,
    library_sources,
    write_package,
)
from cpfkit.errors import CodegenError, ScenarioError
from cpfkit.simulation.scenario import default_scenario
from cpfkit.symbolic.fleet import FleetData
from cpfkit.symbolic.path import Circle, Line
from cpfkit.symbolic.robot import (
    CONTROL_NAMES,
    DIAGNOSTIC_NAMES,
    INPUT_NAMES,
    path_vector,
    rk4_step,
    robot_functions,
)


@pytest.fixture(scope="module")
def fleet():
    return default_scenario().fleet_data()


def test_same_inputs_give_byte_identical_files(fleet):
    a = generate_package(fleet, "double")
    b = generate_package(default_scenario().fleet_data(), "double")
    assert dict(a.files) == dict(b.files)
    assert a.input_hash == b.input_hash
    assert dict(library_sources("float").files) == dict(library_sources("float").files)


def test_every_file_names_versions_and_input_hash(fleet):
    pkg = generate_package(fleet)
    assert set(pkg.files) == {"cpf_gen.c", "cpf_gen.h", "cpf_config.h", "cpf.c", "cpf.h",
                              "cpf_scenario.c", "cpf_scenario.h", "main.c", "Makefile",
                              "CMakeLists.txt"}
    for name, text in pkg.files.items():
        head = "\n".join(text.splitlines()[:4])
        assert f"cpfkit {__version__}" in head, name
        assert f"CasADi {ca.__version__}" in head, name
        assert pkg.input_hash in head, name
        assert re.fullmatch(r"[0-9a-f]{64}", pkg.input_hash)


def test_input_hash_changes_with_every_input(fleet):
    base = generate_package(fleet).input_hash
    other = FleetData(paths=fleet.paths, initial=fleet.initial + 0.5, gains=fleet.gains,
                      leader=fleet.leader, neighbours=fleet.neighbours, dt=fleet.dt,
                      steps=fleet.steps)
    assert generate_package(other).input_hash != base
    assert generate_package(fleet, "float").input_hash != base
    assert library_sources().input_hash != base


def test_generated_code_does_not_depend_on_the_fleet(fleet):
    """Fleet size enters only cpf_scenario.*: the controller is the same for any n."""
    big = FleetData(paths=np.tile(fleet.paths[:1], (50, 1)), initial=np.zeros((50, 7)),
                    gains=fleet.gains, leader=fleet.leader,
                    neighbours=[[(i + 1) % 50] for i in range(50)], dt=0.1, steps=3)
    a, b = generate_package(fleet), generate_package(big)

    def body(text):
        return text.split("*/", 1)[1]

    for name in ("cpf_gen.c", "cpf_gen.h", "cpf.c", "cpf.h", "main.c"):
        assert body(a.files[name]) == body(b.files[name])


def test_floatify_rewrites_calls_and_literals_only():
    code = "a=sin(x)+casadi_fabs(y)*2.+atan2(u,v)-1.5e-03; b=arg[3][0]; /* CasADi 3.8.2. */"
    out = _floatify(code)
    assert "sinf(x)" in out and "atan2f(u,v)" in out and "casadi_fabs(" in out
    assert "2.f" in out and "1.5e-03f" in out and "arg[3][0]" in out
    assert "3.8.2." in out  # versions are not literals


def test_mark_parameters_used():
    code = "static int f(const double** arg, int mem) {\n  return 0;\n}\nvoid g(void) {\n}\n"
    out = _mark_parameters_used(code)
    assert "(void)arg; (void)mem;" in out
    assert "void g(void) {\n}" in out


def test_require_pointers_drops_null_tests_only():
    code = ("  a01=arg[3]? arg[3][1] : 0;\n  a02=arg[12]? arg[12][0] : 0;\n"
            "  if (res[0]!=0) res[0][2]=a26;\n  if (res[1]!=0) res[1][0]=a18;\n"
            "  a03=arg[1]? arg[2][0] : 0;\n  if (res[0]!=0) res[1][0]=a1;\n")
    out = _require_pointers(code)
    assert "a01=arg[3][1];" in out and "a02=arg[12][0];" in out
    assert "  res[0][2]=a26;" in out and "  res[1][0]=a18;" in out
    # a test of another pointer than the one accessed is left as it is
    assert "a03=arg[1]? arg[2][0] : 0;" in out and "if (res[0]!=0) res[1][0]=a1;" in out


@pytest.mark.parametrize("precision", ["double", "float"])
def test_generated_functions_have_no_null_tests_and_say_so(precision):
    files = library_sources(precision).files
    body = files["cpf_gen.c"]
    assert not re.search(r"arg\[\d+\]\?", body) and "!=0) res[" not in body
    for name in ("cpf_gen.c", "cpf_gen.h"):
        assert "Entry points need every arg[i] and res[i] non-null" in files[name]


def test_unknown_precision_is_rejected(fleet):
    with pytest.raises(CodegenError, match="precision must be one of"):
        generate_package(fleet, "half")  # type: ignore[arg-type]


def test_write_package_needs_an_empty_directory(tmp_path, fleet):
    (tmp_path / "keep.txt").write_text("x")
    with pytest.raises(CodegenError, match="must exist and be empty"):
        write_package(library_sources(), tmp_path)
    assert [p.name for p in tmp_path.iterdir()] == ["keep.txt"]


def test_robot_functions_have_named_inputs_and_outputs():
    f = robot_functions()
    assert f["controller"].name_in() == list(INPUT_NAMES)
    assert f["controller"].name_out() == ["control", "diagnostics"]
    assert f["rk4"].name_in() == [*INPUT_NAMES, "h"]
    assert len(CONTROL_NAMES) == 3 and len(DIAGNOSTIC_NAMES) == 5
    assert all(name.startswith("cpf_gen_") for name in (g.name() for g in f.values()))


def test_controller_force_is_the_coordination_law():
    """F = -a (v - R v_L) - b R lxi + R v_L_dot (eqs. 8, 9, 18), numbers by hand."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        state = rng.uniform(-2, 2, 7)
        R = rng.uniform(0.5, 5)
        path = [0.0, 0.0, 0.0, 1 / R, R]
        gains = [1, 0.5, 1, 1, 0.5, *rng.uniform(0.1, 3, 2)]
        leader = rng.uniform(-1, 1, 2)
        lxi = rng.uniform(-1, 1)
        control, diag = robot_functions()["controller"](state, path, gains, leader, lxi)
        a, b = gains[5], gains[6]
        eta = state[3] - R * leader[0]
        expected = -a * eta - b * R * lxi + R * leader[1]
        assert float(control[0]) == pytest.approx(expected, rel=1e-14, abs=1e-14)
        assert float(diag[3]) == pytest.approx(state[5] / R, rel=1e-15)
        assert float(diag[4]) == pytest.approx(eta, rel=1e-14, abs=1e-15)


def test_rhs_is_unicycle_and_dynamics():
    f = robot_functions()
    args = ([0.3, -0.2, 0.7, 1.3, 0.4, 2.0, 2.0], [0, 0, 0.1, 0.25, 4.0], [1, 0.8, 1, 2, 0.5, 2, 1],
            [0.1, 0.0], 0.05)
    rate = np.asarray(f["rhs"](*args)).ravel()
    control, _ = f["controller"](*args)
    control = np.asarray(control).ravel()
    assert rate[0] == pytest.approx(1.3 * math.cos(0.7))
    assert rate[1] == pytest.approx(1.3 * math.sin(0.7))
    assert rate[2] == pytest.approx(0.4)
    np.testing.assert_allclose(rate[3:6], control, rtol=1e-15)
    assert rate[6] == rate[5]  # tau moves with s on lines and circles (|q'| = 1)


def test_rhs_heading_from_the_frame_is_cos_and_sin_of_psi():
    # x_dot, y_dot use cos/sin of psi_T + psi_e (wrapped); compare with numpy's cos/sin psi
    # far from the path heading, on many laps of a circle and on a line.
    rng = np.random.default_rng(3)
    count = 2000
    psi = rng.uniform(-60, 60, count)
    s = rng.uniform(0, 500, count)
    v = rng.uniform(-2, 2, count)
    kappa = rng.choice([0.0, 0.5, -0.25], count)
    f = robot_functions()["rhs"].map(count)
    state = np.vstack([rng.uniform(-5, 5, (2, count)), psi, v, rng.uniform(-1, 1, count), s, s])
    path = np.vstack([np.zeros((2, count)), rng.uniform(-3, 3, count), kappa,
                      np.where(kappa == 0, 1.0, 1 / np.maximum(np.abs(kappa), 1e-9))])
    gains = np.tile([[1, 0.8, 1, 2, 0.5, 2, 1]], (count, 1)).T
    rate = np.asarray(f(state, path, gains, np.tile([[0.1], [0.0]], count), np.zeros(count)))
    np.testing.assert_allclose(rate[0], v * np.cos(psi), rtol=0, atol=1e-13)
    np.testing.assert_allclose(rate[1], v * np.sin(psi), rtol=0, atol=1e-13)


def test_rk4_step_has_fifth_order_local_error():
    """y' = y: |RK4 - exp(h)| ~ h^5 / 120."""
    errors = [abs(float(rk4_step(lambda y: y, 1.0, h)) - math.exp(h)) for h in (0.1, 0.05)]
    assert 28 < errors[0] / errors[1] < 36


def test_generated_rk4_equals_rk4_of_generated_rhs():
    f = robot_functions()
    args = [ca.DM([0.1, -0.5, 0.2, 0.8, 0.0, 0.3, 0.3]), ca.DM([0, 0, 0, 0.5, 2]),
            ca.DM([1, 0.8, 1, 2, 0.5, 2, 1]), ca.DM([0.1, 0]), 0.02]
    ref = rk4_step(lambda y: f["rhs"](y, *args[1:]), args[0], 0.05)
    np.testing.assert_allclose(np.asarray(f["rk4"](*args, 0.05)), np.asarray(ref), rtol=1e-14)


@pytest.mark.parametrize("v", [0.0, 1.0, -1.0])
@pytest.mark.parametrize("y_e", [0.0, 1e-300, 1e150, -1e150])
def test_no_nan_at_edges(v, y_e):
    """sign(0), y_e = 0 with psi_e = sigma = 0, huge |y_e|: every output finite."""
    f = robot_functions()
    state = [0.0, y_e, 0.0, v, 0.0, 0.0, 0.0]
    for path in ([0, 0, 0, 0, 1], [0, 0, 0, 0.5, 2]):
        out = f["controller"](state, path, [1, 1.0, 1, 2, 0.5, 2, 1], [0.1, 0], 0.0)
        assert all(np.all(np.isfinite(np.asarray(o))) for o in out)


def test_path_vector():
    assert path_vector(Line(point=(1.0, 2.0), heading=0.5)) == (1.0, 2.0, 0.5, 0.0, 1.0)
    x0, y0, h0, kappa, R = path_vector(Circle(radius=2.0, direction="cw"))
    assert (x0, y0, kappa, R) == (2.0, 0.0, -0.5, 2.0) and h0 == pytest.approx(-math.pi / 2)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"paths": [[0, 0, 0, 0]]}, r"fleet.paths must have shape \(1, 5\)"),
    ({"initial": [[0, 0, 0, float("nan"), 0, 0, 0]]}, "fleet.initial must be finite"),
    ({"neighbours": [[0]]}, r"fleet.neighbours\[0\] must hold indices"),
    ({"dt": 0.0}, "fleet.dt must be finite and > 0"),
    ({"steps": -1}, "fleet.steps must be an integer >= 0"),
])
def test_fleet_data_validation(kwargs, match):
    base = {"paths": [[0, 0, 0, 0, 1]], "initial": [[0] * 7], "gains": [1] * 7,
            "leader": [0.1, 0], "neighbours": [[]], "dt": 0.1, "steps": 1}
    with pytest.raises(ScenarioError, match=match):
        FleetData(**{**base, **kwargs})


def test_fleet_arrays_are_read_only(fleet):
    with pytest.raises(ValueError, match="read-only"):
        fleet.paths[0, 0] = 1.0
