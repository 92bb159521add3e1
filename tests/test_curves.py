"""General paths: curves q(tau), their copies, and the whole pipeline on them."""

from __future__ import annotations

import json
import math
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from scipy.interpolate import BSpline

from cpfkit.errors import ScenarioError
from cpfkit.simulation.scenario import Robot, Scenario, load_scenario
from cpfkit.simulation.simulate import simulate
from cpfkit.symbolic.composite import CompositeCurve, Piece
from cpfkit.symbolic.curve import CurvePath, ExpressionCurve
from cpfkit.symbolic.path_family import ARC, CurveFamily, path_family
from cpfkit.symbolic.robot import STATE_NAMES, robot_functions
from cpfkit.symbolic.spline import SplineCurve, waypoint_curve
from tests._scenarios import rk4_error_ratios

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = {"figure_eight": ROOT / "examples" / "figure_eight.toml",
            "lawnmower": ROOT / "examples" / "lawnmower.toml",
            "racetrack": ROOT / "examples" / "racetrack.toml"}
REFERENCE = Path(__file__).parent / "reference" / "arc_paths_before_curves.json"


# ------------------------------------------------------------------ lines and circles unchanged
def _arc_scenarios():
    """The scenarios of ``reference/arc_paths_before_curves.json`` (written before curves)."""
    from cpfkit.simulation.scenario import default_scenario
    from cpfkit.symbolic.path import Circle, Line

    yield "paper_section4", default_scenario().with_time(duration=60.0)
    robots = [Robot(Line(point=(0.0, 3.0 * k), heading=0.3), x=-1.0, y=3.0 * k + 1.5 - k,
                    psi=0.2 * k, v=0.5, r=0.1, s=0.5 * k) for k in range(3)]
    yield "lines", Scenario(robots, [[1, 2], [2, 3], [3, 1]], leader_speed=0.5, duration=40.0)
    robots = [Robot(Circle(center=(1.0, -2.0), radius=2.0 + k, direction="cw", start_angle=0.7),
                    x=0.5, y=1.0, psi=-1.0, v=0.3, r=0.0, s=0.2 * k) for k in range(2)]
    yield "cw_smooth", Scenario(robots, [[1, 2], [2, 1]], leader_speed=0.1,
                                duration=40.0).with_law("smooth", 0.05)


@pytest.mark.parametrize("backend", ["c", "casadi"])
def test_lines_and_circles_are_unchanged_by_general_paths(backend, build_cache):
    """The trajectories of lines and circles match those recorded before curves, to 1e-12."""
    reference = json.loads(REFERENCE.read_text())
    for name, scenario in _arc_scenarios():
        assert scenario.family is ARC
        run = simulate(scenario, backend=backend, cache=build_cache)
        ref = reference[f"{name}/{backend}"]
        rows = list(range(0, run.t.size, 500))
        np.testing.assert_allclose(run.states[rows, :, :6], ref["states"], rtol=0, atol=1e-12)
        np.testing.assert_allclose(run.controls[rows], ref["controls"], rtol=0, atol=1e-12)
        np.testing.assert_allclose(run.diagnostics[rows], ref["diagnostics"], rtol=0,
                                   atol=1e-12)
        # on a line or circle the curve parameter is the arc length
        np.testing.assert_array_equal(run.series("tau"), run.series("s"))


# ------------------------------------------------------------------ the geometry of a curve
def _scipy_spline(curve: SplineCurve) -> BSpline:
    return BSpline(np.array(curve.knots), np.array(curve.coefficients), curve.degree)


def test_spline_jet_is_scipys_bspline_and_its_derivatives():
    curve = waypoint_curve([[0, 0], [3, 1], [5, 4], [4, 7], [1, 8]])
    spline = _scipy_spline(curve)
    tau = np.linspace(*curve.domain, 301)
    jet = curve.jet(tau)
    for order in range(4):
        np.testing.assert_allclose(jet[:, 2 * order:2 * order + 2], spline(tau, order),
                                   rtol=1e-12, atol=1e-12)


def test_waypoint_spline_passes_through_every_point_and_is_c3():
    points = [[0, 0], [3, 1], [5, 4], [4, 7], [1, 8], [-2, 6]]
    for closed in (False, True):
        curve = waypoint_curve(points, closed=closed)
        spline = _scipy_spline(curve)
        knots = np.unique(curve.knots)
        sites = knots[(knots >= curve.domain[0]) & (knots <= curve.domain[1])]  # chord lengths
        chords = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(
            points + [points[0]] * closed, axis=0).T))])
        np.testing.assert_allclose(sites, chords, rtol=1e-14, atol=1e-14)
        x, y = CurvePath(curve).points(sites[:len(points)])
        np.testing.assert_allclose(np.column_stack([x, y]), points, atol=1e-12)
        inner = sites[1:-1]
        for order in range(4):  # q, q', q'', q''' continuous at every knot
            left = spline(inner - 1e-9, order)
            right = spline(inner + 1e-9, order)
            assert np.max(np.abs(left - right)) < 1e-5 * (1 + np.max(np.abs(left)))


def test_open_curve_goes_on_along_its_end_tangent():
    curve = waypoint_curve([[0, 0], [5, 0], [5, 5]])
    t0, t1 = curve.domain
    for end, outside in ((t0, t0 - 2.0), (t1, t1 + 3.0)):
        at, beyond = curve.jet(np.array([end, outside]))
        np.testing.assert_allclose(beyond[:2], at[:2] + (outside - end) * at[2:4], atol=1e-12)
        np.testing.assert_allclose(beyond[2:4], at[2:4], atol=1e-15)
        assert np.all(beyond[4:] == 0)
        assert np.max(np.abs(at[4:])) < 1e-12  # q'' = q''' = 0 at the ends: the join is C^3
    g = CurvePath(curve).geometry(np.array([t1 + 1.0, t1 + 100.0]))
    assert np.all(g["c_c"] == 0) and np.all(g["dc_ds"] == 0)


def test_closed_curve_is_periodic():
    curve = waypoint_curve([[0, 0], [4, 2], [8, 0], [4, -2]], closed=True)
    period = curve.domain[1] - curve.domain[0]
    tau = np.linspace(-3, 20, 97)
    np.testing.assert_allclose(curve.jet(tau + 3 * period), curve.jet(tau), atol=1e-10)
    assert curve.arc_length(curve.domain[0] + 2 * period) == pytest.approx(2 * curve.length)


def test_arc_length_and_its_inverse():
    curve = waypoint_curve([[0, 0], [3, 1], [5, 4], [4, 7]])
    # the arc length of a spline by a second method: adaptive quadrature of |q'| (scipy)
    from scipy.integrate import quad

    spline = _scipy_spline(curve)
    tau = 0.7 * curve.domain[1]
    breaks = [k for k in np.unique(curve.knots) if 0 < k < tau]
    direct, _ = quad(lambda t: float(np.hypot(*spline(t, 1))), 0.0, tau, points=breaks,
                     epsabs=0.0, epsrel=1e-12, limit=200)
    assert curve.arc_length(tau) == pytest.approx(direct, rel=1e-11)
    for s in (-2.0, 0.0, 1.3, curve.length / 2, curve.length, curve.length + 4.0):
        assert curve.arc_length(curve.parameter_at(s)) == pytest.approx(s, abs=1e-10)


def test_curvature_of_a_circle_given_as_an_expression():
    """A circle of radius 2 as a CasADi expression: c_c = 1/2, dc_c/ds = 0, |q'| = 2."""
    curve = ExpressionCurve(lambda t: (2 * ca.cos(t), 2 * ca.sin(t)), (0.0, 2 * math.pi),
                            closed=True)
    g = CurvePath(curve).geometry(np.linspace(0, 7, 15))
    np.testing.assert_allclose(g["c_c"], 0.5, rtol=1e-14)
    np.testing.assert_allclose(g["dc_ds"], 0.0, atol=1e-14)
    np.testing.assert_allclose(g["speed"], 2.0, rtol=1e-15)
    assert curve.length == pytest.approx(4 * math.pi, rel=1e-13)


def test_scaled_copy_has_radius_scale_and_curvature_over_scale():
    curve = waypoint_curve([[0, 0], [4, 2], [8, 0], [4, -2]], closed=True)
    base, copy = CurvePath(curve), CurvePath(curve, scale=2.5, center=(4.0, 0.0),
                                             translate=(1.0, -1.0))
    tau = np.linspace(0, 10, 11)
    g0, g1 = base.geometry(tau), copy.geometry(tau)
    np.testing.assert_allclose(g1["c_c"], g0["c_c"] / 2.5, rtol=1e-12)
    np.testing.assert_allclose(g1["dc_ds"], g0["dc_ds"] / 2.5 ** 2, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(g1["psi_T"], g0["psi_T"], atol=1e-14)
    x0, y0 = base.points(tau)
    x1, y1 = copy.points(tau)
    np.testing.assert_allclose(x1, 4.0 + 2.5 * (x0 - 4.0) + 1.0, atol=1e-12)
    np.testing.assert_allclose(y1, 2.5 * y0 - 1.0, atol=1e-12)
    assert copy.radius == 2.5 and copy.arc_length(3.0) == pytest.approx(2.5 * base.arc_length(3))


# ------------------------------------------------------------------ the closed loop on a curve
def test_curve_parameter_moves_at_s_dot_over_speed():
    curve = waypoint_curve([[0, 0], [4, 2], [8, 0], [4, -2]], closed=True)
    family, paths = path_family([CurvePath(curve, scale=1.5)])
    f = robot_functions(family=family)
    state = [0.3, -0.4, 0.2, 0.7, 0.1, 1.0, 2.0]
    args = (state, paths[0], [1, 0.8, 1, 2, 0.5, 2, 1], [0.5, 0], 0.1)
    rate = np.asarray(f["rhs"](*args)).ravel()
    speed = float(CurvePath(curve, scale=1.5).geometry(np.array([2.0]))["speed"][0])
    assert rate[6] == pytest.approx(rate[5] / speed, rel=1e-14)
    control, diag = (np.asarray(v).ravel() for v in f["controller"](*args))
    assert rate[5] == control[2]  # s_dot of eq. (4)
    assert diag[3] == pytest.approx(1.0 / 1.5)  # xi = s / R with R = scale


@pytest.fixture(scope="module")
def example_runs(build_cache):
    runs = {}
    for name, path in EXAMPLES.items():
        if name == "racetrack":
            continue
        scenario = load_scenario(path)
        runs[name] = {b: simulate(scenario, backend=b, cache=build_cache)
                      for b in ("c", "casadi")}
    return runs


@pytest.mark.parametrize("name", ["figure_eight", "lawnmower"])
def test_examples_converge_and_the_backends_agree(name, example_runs):
    c, cas = example_runs[name]["c"], example_runs[name]["casadi"]
    assert isinstance(c.scenario.family, CurveFamily) and c.scenario.formation.covered
    final = c.diagnostics[-1]
    print(name, "final |x_e|, |y_e|, |psi_e|, |eta|:", np.abs(final[:, [0, 1, 2, 4]]).max(0))
    assert np.abs(final[:, 1]).max() < 1e-6  # y_e
    assert np.abs(final[:, [0, 2, 4]]).max() < 1e-6  # x_e, psi_e, eta
    assert np.abs(c.coordination_errors()[1][-1]).max() < 1e-6  # xi_i - xi_j on the edges
    for key in ("states", "controls", "diagnostics"):
        gap = np.max(np.abs(getattr(c, key) - getattr(cas, key)))
        print(name, key, "C vs CasADi:", gap)
        assert gap <= 1e-9


def test_lawnmower_robots_end_one_metre_apart(example_runs):
    """Coordinated translated copies keep the translation between the robots."""
    states = example_runs["lawnmower"]["c"].states[-1]
    np.testing.assert_allclose(np.diff(states[:, 0]), 0.0, atol=1e-6)
    np.testing.assert_allclose(np.diff(states[:, 1]), 1.0, atol=1e-6)


def test_scaled_copies_coordinate_at_speeds_r_v_l(build_cache):
    """Three eights scaled by 1, 1.5, 2 about their centre: R_i = scale_i, v_i -> R_i v_L."""
    curve = load_scenario(EXAMPLES["figure_eight"]).robots[0].path.curve
    robots = [Robot(CurvePath(curve, scale=c, template="eight"), x=0.5 * c, y=-0.4, psi=0.6,
                    v=0.5) for c in (1.0, 1.5, 2.0)]
    scenario = Scenario(robots, [[1, 2], [2, 3], [3, 1]], leader_speed=0.4, duration=80.0)
    assert scenario.formation.covered
    run = simulate(scenario, backend="c", cache=build_cache)
    np.testing.assert_allclose(run.states[-1, :, 3], [0.4, 0.6, 0.8], atol=1e-6)
    xi = run.series("xi")[-1]
    assert np.ptp(xi) < 1e-6
    # equal xi: each robot sits at the same point of its own copy, scaled about the centre
    x, y = run.states[-1, :, 0], run.states[-1, :, 1]
    np.testing.assert_allclose(x / [1.0, 1.5, 2.0], x[0], atol=1e-5)
    np.testing.assert_allclose(y / [1.0, 1.5, 2.0], y[0], atol=1e-5)


def test_a_lemniscate_from_python(build_cache):
    """Any CasADi expression q(tau): the lemniscate of Bernoulli, followed in C and CasADi."""
    a = 6.0

    def bernoulli(t):
        d = 1 + ca.sin(t) ** 2
        return (a * ca.cos(t) / d, a * ca.sin(t) * ca.cos(t) / d)

    curve = ExpressionCurve(bernoulli, (0.0, 2 * math.pi), closed=True)
    robots = [Robot(CurvePath(curve, translate=(0.0, dy)), x=1.0, y=dy + 0.5, psi=0.3, v=0.4)
              for dy in (0.0, 5.0)]
    scenario = Scenario(robots, [[1, 2], [2, 1]], leader_speed=0.5, duration=60.0)
    runs = [simulate(scenario, backend=b, cache=build_cache) for b in ("c", "casadi")]
    assert np.max(np.abs(runs[0].states - runs[1].states)) <= 1e-9
    assert np.abs(runs[0].diagnostics[-1, :, :3]).max() < 1e-6
    assert scenario.formation.covered


def test_independent_curves_are_simulated_but_not_covered(build_cache):
    first = waypoint_curve([[0, 0], [10, 0], [20, 3]])
    second = waypoint_curve([[0, 4], [10, 5], [20, 4]])
    robots = [Robot(CurvePath(c), x=0.0, y=y, psi=0.0, v=0.5) for c, y in ((first, -0.5),
                                                                          (second, 4.5))]
    scenario = Scenario(robots, [[1, 2], [2, 1]], leader_speed=0.5, duration=20.0)
    assert not scenario.formation.covered
    assert "does not cover" in scenario.formation.reason
    run = simulate(scenario, backend="c", cache=build_cache)
    assert np.all(np.isfinite(run.states))
    assert len(scenario.family.templates) == 2


def test_rk4_order_on_a_general_path(build_cache):
    """RK4 on a curve without y_e sign changes: error ratios 12 to 20 for halved dt."""
    curve = waypoint_curve([[0, 0], [4, 2], [8, 0], [4, -2]], closed=True)
    robots = [Robot(CurvePath(curve, translate=(0.0, 3.0 * k)), x=-0.6, y=3.0 * k + 0.4,
                    psi=1.2, v=0.8) for k in range(2)]
    scenario = Scenario(robots, [[1, 2], [2, 1]], leader_speed=0.6, duration=4.0)
    fine = simulate(scenario.with_time(dt=0.005), backend="c", cache=build_cache)
    y_e = fine.series("y_e")
    assert np.all(np.sign(y_e) == np.sign(y_e[0])) and fine.series("v").min() > 0
    errors, ratios = rk4_error_ratios(scenario, 1e-13, build_cache)
    print("RK4 on a curve, errors vs solve_ivp:", errors, "ratios:", ratios)
    assert errors[0.025] > 1e-10
    for ratio in ratios:
        assert 12 <= ratio <= 20


# ------------------------------------------------------------------ bad curves
def _cusp(at: float) -> SplineCurve:
    """The quartic ((t - at)^2, (t - at)^3) on [0, 1] as a B-spline: q'(at) = 0, a cusp."""
    from scipy.interpolate import make_interp_spline

    t = np.linspace(0.0, 1.0, 7)
    b = make_interp_spline(t, np.column_stack([(t - at) ** 2, (t - at) ** 3]), k=4)
    return SplineCurve(tuple(b.t), tuple(map(tuple, b.c)), 4)


@pytest.mark.parametrize("make, match", [
    (lambda: waypoint_curve([[0, 0]]), r"path.points must list at least 2 points, got 1"),
    (lambda: waypoint_curve([[0, 0], [1, 1]], closed=True),
     r"path.points must list at least 3 points, got 2"),
    (lambda: waypoint_curve([[0, 0], [1, 1], [1, 1], [2, 0]]),
     r"path.points\[2\] must differ from path.points\[1\]"),
    (lambda: waypoint_curve([[0, 0], [1, 1], [2, 0], [0, 0]], closed=True),
     r"must not repeat the first point at the end"),
    (lambda: waypoint_curve([[0, 0], [1, float("nan")]]), r"path.points\[1\] must be finite"),
    (lambda: SplineCurve.from_control_points([[0, 0], [1, 1], [2, 0], [3, 1]], 3),
     r"path.degree must be >= 4 so that the path is C\^3"),
    (lambda: SplineCurve.from_control_points([[1, 1]] * 6, 5),
     r"path.points\[1\] must differ from path.points\[0\]"),
    (lambda: SplineCurve((0, 0, 0, 0, 0, 1, 1, 1, 1, 1), ((2, 2),) * 5, 4),
     r"path must have a length > 0"),
    (lambda: CurvePath(waypoint_curve([[0, 0], [1, 1]]), scale=0.0),
     r"path.scale must be finite and > 0, got 0.0"),
    (lambda: _cusp(0.5), r"path must be a regular curve \(\|q'\(tau\)\| > 0\), got \|q'\| = "
                         r"[0-9.e-]+ at tau = 0.5 "),
    (lambda: _cusp(0.4321), r"got \|q'\| = [0-9.e-]+ at tau = 0.4321 "),  # not on a sample
])
def test_bad_curves_name_the_field(make, match):
    with pytest.raises(ScenarioError, match=match):
        make()


def test_state_has_the_curve_parameter_last():
    assert STATE_NAMES[-2:] == ("s", "tau")


# ------------------------------------------------------------------ the C package of a curve
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]
SOURCES = ["cpf_gen.c", "cpf.c", "cpf_scenario.c", "main.c"]


def _eight(duration: float = 20.0) -> Scenario:
    return load_scenario(EXAMPLES["figure_eight"]).with_time(duration=duration)


def test_curve_package_bakes_the_spline_in_as_constant_data():
    from cpfkit.codegen.package import generate_package

    scenario = _eight()
    package = generate_package(scenario.fleet_data())
    config, gen = package.files["cpf_config.h"], package.files["cpf_gen.c"]
    assert "#define CPF_PATH_CURVE 1" in config and "#define CPF_PATH_CURVES 1" in config
    assert "#define CPF_PATH_FIELDS(X) X(curve) X(ox) X(oy) X(scale) X(R)" in config
    for word in ("malloc", "calloc", "realloc", "free("):
        assert word not in gen  # no heap
    assert "casadi_low" in gen  # the segment lookup ...
    curve = scenario.robots[0].path.curve
    assert f"{curve.knots[7]!r}" in gen  # ... and the knots are constants of the code
    # the same curve gives the same code; another curve gives other code
    assert generate_package(_eight().fleet_data()).files == package.files
    other = load_scenario(EXAMPLES["lawnmower"]).fleet_data()
    assert generate_package(other).files["cpf_gen.c"] != gen
    # lines and circles keep their run-time path data
    from cpfkit.simulation.scenario import default_scenario

    arc = generate_package(default_scenario().fleet_data()).files["cpf_config.h"]
    assert "X(x0) X(y0) X(h0) X(kappa) X(R)" in arc and "CPF_PATH_CURVE" not in arc


def test_segment_lookup_is_binary_search():
    """CasADi's casadi_low with lookup mode 2 (binary): O(log m) per evaluation."""
    from cpfkit.codegen.package import generate_package

    gen = generate_package(_eight().fleet_data()).files["cpf_gen.c"]
    modes = {int(m) for m in __import__("re").findall(r"casadi_s\d+\[\d+\] = \{(\d)\}", gen)}
    assert "case 2:" in gen and "pivot = (stop+start)/2" in gen
    assert 2 in modes


@pytest.mark.parametrize("precision", ["double", "float"])
def test_curve_package_builds_strictly_and_matches_the_c_backend(tmp_path, precision,
                                                                 build_cache):
    import subprocess

    from cpfkit.codegen.package import generate_package, write_package

    scenario = _eight()
    write_package(generate_package(scenario.fleet_data(), precision), tmp_path)
    flags = ["-O2", "-D_GNU_SOURCE", "-DCPF_TRAP_FE"]
    if precision == "float":
        flags += ["-Wdouble-promotion", "-Wfloat-conversion"]
    subprocess.run(["gcc", *STRICT, *flags, "-o", "example", *SOURCES, "-lm"], cwd=tmp_path,
                   check=True, capture_output=True)
    run = subprocess.run(["./example", "out.csv"], cwd=tmp_path, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr  # no trapped FP exception
    data = np.loadtxt(tmp_path / "out.csv", delimiter=",", skiprows=1)
    reference = simulate(scenario, backend="c", cache=build_cache).table()[1]
    assert np.all(np.isfinite(data))
    gap = np.max(np.abs(data - reference))
    print(precision, "main.c vs the C backend:", gap)
    if precision == "double":
        assert gap == 0.0  # the same code
    else:
        assert gap < 0.05 and np.max(np.abs(data[:, 1:3] - reference[:, 1:3])) < 0.02


# ------------------------------------------------------------------ composite paths
def _racetrack() -> Scenario:
    return load_scenario(EXAMPLES["racetrack"])


def test_composite_pieces_join_with_continuous_heading_and_curvature():
    curve = _racetrack().robots[0].path.curve
    assert curve.closed and curve.segments == 8
    breaks = curve.breakpoints()
    eps = 1e-9
    path = CurvePath(curve)
    left, right = path.geometry(breaks[1:-1] - eps), path.geometry(breaks[1:-1] + eps)
    x_l, y_l = path.points(breaks[1:-1] - eps)
    x_r, y_r = path.points(breaks[1:-1] + eps)
    assert np.max(np.hypot(x_l - x_r, y_l - y_r)) < 1e-8  # position
    assert np.max(np.abs(left["psi_T"] - right["psi_T"])) < 1e-8  # heading (G1)
    assert np.max(np.abs(left["c_c"] - right["c_c"])) < 1e-7  # curvature (G2 transitions)
    # exact lines and arcs: c_c = 0 on the lines, 1/2.5 on the arcs
    mids = (breaks[:-1] + breaks[1:]) / 2
    c_c = path.geometry(mids)["c_c"]
    np.testing.assert_allclose(c_c[[0, 4]], 0.0, atol=1e-15)
    np.testing.assert_allclose(c_c[[2, 6]], 0.4, rtol=1e-14)
    # the transitions' dc_c/ds jumps at their ends: N jumps there, and the joints say so
    joints = curve.joints()
    assert len(joints) == 8 and all("dc_c/ds jumps" in what for _, what in joints)


def test_a_line_meeting_an_arc_is_a_curvature_jump_that_is_reported():
    curve = CompositeCurve((0.0, 0.0), 0.0, (Piece("line", length=5.0),
                                             Piece("arc", radius=2.0, angle=1.0)))
    joints = curve.joints()
    assert joints[0][0] == 5.0 and "c_c jumps from 0 to 0.5" in joints[0][1]
    assert "end of arc: c_c jumps from 0.5 to 0" in joints[1][1]


def test_composite_closure_is_checked():
    with pytest.raises(ScenarioError, match=r"path must end where it starts"):
        CompositeCurve((0.0, 0.0), 0.0, (Piece("line", length=5.0),
                                         Piece("arc", radius=2.0, angle=3.0)), closed=True)


def test_racetrack_of_scaled_copies_converges_in_c_and_casadi(build_cache):
    scenario = _racetrack()
    assert scenario.formation.covered
    runs = [simulate(scenario, backend=b, cache=build_cache) for b in ("c", "casadi")]
    gap = np.max(np.abs(runs[0].states - runs[1].states))
    print("racetrack C vs CasADi:", gap, "final errors:",
          np.abs(runs[0].diagnostics[-1, :, :3]).max())
    assert gap <= 1e-9
    # N jumps at each joint of a transition (dc_c/ds jumps), so the RK4 step across a joint
    # makes an O(dt) error in r that then decays: the errors stay at ~1e-6 on this track,
    # where on the C^3 examples they reach 1e-11.
    assert np.abs(runs[0].diagnostics[-1, :, :3]).max() < 1e-5
    np.testing.assert_allclose(runs[0].states[-1, :, 3], [0.5, 0.7], atol=1e-6)  # R_i v_L


# ------------------------------------------------------------------ what the reports say
def test_reports_say_whether_proposition_2_covers_the_paths():
    from cpfkit.coordination.analysis import eigen_report
    from cpfkit.reports.eigen import format_eigen_report
    from cpfkit.reports.run_report import curve_notes

    first = waypoint_curve([[0, 0], [10, 0], [20, 3]])
    second = waypoint_curve([[0, 4], [10, 5], [20, 4]])
    apart = Scenario([Robot(CurvePath(c), x=0.0, y=y, psi=0.0, v=0.5)
                      for c, y in ((first, 0.0), (second, 4.0))], [[1, 2], [2, 1]],
                     leader_speed=0.5, duration=10.0)
    copies = load_scenario(EXAMPLES["figure_eight"])
    for scenario, covered in ((apart, False), (copies, True)):
        report = eigen_report(scenario.graph, scenario.coordination,
                              radii=[r.path.radius for r in scenario.robots],
                              formation=scenario.formation)
        text = format_eigen_report(report)
        data = json.loads(format_eigen_report(report, "json"))
        assert data["formation"]["covered"] is covered
        assert ("NOT COVERED" in text) is not covered and "Proposition 2" in text
        notes = " ".join(b.text for b in curve_notes(scenario))
        assert ("Proposition 2 does NOT cover this formation" in notes) is not covered
        assert "tau_dot = s_dot / |q'(tau)|" in notes
    assert "is C^3 throughout" in " ".join(b.text for b in curve_notes(copies))


def test_the_run_report_lists_the_joints_where_n_jumps():
    from cpfkit.reports.run_report import curve_notes

    text = " ".join(b.text for b in curve_notes(_racetrack()))
    assert "The torque N jumps at the joints of 'track'" in text
    assert text.count("m (") == 8 and "s = 12 m (line -> transition: dc_c/ds jumps)" in text


def test_a_line_beside_a_curve_joins_the_curve_family_once(build_cache):
    """A line among curves becomes a curve too, the same one each time (no rebuild)."""
    from cpfkit.symbolic.path import Line

    curve = waypoint_curve([[0, 0], [10, 0], [20, 3]])
    robots = [Robot(CurvePath(curve), x=0.0, y=-0.5, psi=0.0, v=0.5),
              Robot(Line(point=(0.0, 4.0), heading=0.0), x=0.0, y=4.5, psi=0.0, v=0.5)]
    scenario = Scenario(robots, [[1, 2], [2, 1]], leader_speed=0.5, duration=20.0)
    assert scenario.family == scenario.family and len(scenario.family.templates) == 2
    assert not scenario.formation.covered  # a line and a spline are not copies of one path
    runs = [simulate(scenario, backend=b, cache=build_cache) for b in ("c", "casadi")]
    assert np.max(np.abs(runs[0].states - runs[1].states)) <= 1e-9
    assert np.abs(runs[0].diagnostics[-1, 1, :3]).max() < 1e-6  # the line is followed
