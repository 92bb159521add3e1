"""The smooth sigma as a scenario option: parsing, validation and its use by every consumer."""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest

from cpfkit.errors import GainsError, ScenarioError
from cpfkit.simulation.scenario import Scenario, default_scenario, load_scenario, parse_scenario
from cpfkit.simulation.simulate import simulate
from cpfkit.symbolic.control_law import (
    DEFAULT_DELTA,
    PathFollowingLaw,
    SmoothSigmaLaw,
    law_label,
    law_options,
)
from cpfkit.symbolic.fleet import FleetData
from cpfkit.symbolic.functions import evaluate, law_function
from cpfkit.symbolic.robot import robot_functions
from tests._scenarios import CROSSING, crossing_toml


def _with_gains(**gains: object) -> dict:
    doc = copy.deepcopy(CROSSING)
    doc["gains"] = gains
    return doc


# ------------------------------------------------------------------------------ scenario files
@pytest.mark.parametrize(("gains", "law"), [
    ({}, PathFollowingLaw()),
    ({"sigma": "paper"}, PathFollowingLaw()),
    ({"sigma": "smooth"}, SmoothSigmaLaw(DEFAULT_DELTA)),
    ({"sigma": "smooth", "delta": 0.1}, SmoothSigmaLaw(0.1)),
    ({"sigma": "smooth", "delta": 1, "eps0": 2.0}, SmoothSigmaLaw(1.0)),
])
def test_gains_sigma_and_delta_select_the_law(gains, law):
    scenario = parse_scenario(_with_gains(**gains))
    assert scenario.law == law and type(scenario.law) is type(law)
    assert scenario.fleet_data().law == law


def test_the_law_is_read_from_a_file_with_decimals(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(crossing_toml(0.05))
    law = load_scenario(path).law
    assert law == SmoothSigmaLaw(0.05) and isinstance(law_options(law)["delta"], float)


@pytest.mark.parametrize(("gains", "message"), [
    ({"sigma": "bumpy"}, "gains.sigma must be one of 'paper', 'smooth', got 'bumpy'"),
    ({"sigma": 1}, "gains.sigma must be one of 'paper', 'smooth', got 1"),
    ({"delta": 0.1}, "gains.delta is allowed only with gains.sigma = 'smooth' (gains.sigma is "
                     "'paper', the default), got delta = 0.1"),
    ({"sigma": "paper", "delta": 0.1}, "gains.delta is allowed only with gains.sigma = 'smooth' "
                                       "(gains.sigma is 'paper', given), got delta = 0.1"),
    ({"sigma": "smooth", "delta": 0.5}, "gains.delta must be < gains.eps0 = 0.5 (the smooth "
                                        "sigma needs 0 < delta < eps0), got 0.5"),
    ({"sigma": "smooth", "delta": 0.2, "eps0": 0.1}, "gains.delta must be < gains.eps0 = 0.1"),
    ({"sigma": "smooth", "delta": 0.0}, "gains.delta must be finite and > 0, got 0.0"),
    ({"sigma": "smooth", "delta": -0.1}, "gains.delta must be finite and > 0, got -0.1"),
    ({"sigma": "smooth", "delta": float("nan")}, "gains.delta must be finite, got nan"),
    ({"sigma": "smooth", "delta": "0.1"}, "gains.delta must be a number, got '0.1'"),
    ({"sigma": "smooth", "delta": True}, "gains.delta must be a number, got True"),
    ({"sigma": "smooth", "width": 0.1}, "gains.width is not a known key (allowed: k1, k2, k3, "
                                        "k4, eps0, a, b, sigma, delta)"),
])
def test_bad_sigma_or_delta_names_the_field_the_rule_and_the_value(gains, message):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(_with_gains(**gains))
    assert message in str(info.value)


def test_scenario_checks_its_law_against_its_gains():
    scenario = parse_scenario(_with_gains(sigma="smooth", delta=0.3))
    with pytest.raises(GainsError, match=r"gains.delta must be < gains.eps0 = 0.2"):
        dataclasses.replace(scenario, gains=dataclasses.replace(scenario.gains, eps0=0.2))
    with pytest.raises(ScenarioError, match="law must be a PathFollowingLaw, got 'smooth'"):
        dataclasses.replace(scenario, law="smooth")
    assert Scenario(scenario.robots, [], leader_speed=0.5).law == PathFollowingLaw()


def test_with_law_keeps_what_is_not_given():
    paper = default_scenario()
    smooth = paper.with_law("smooth", 0.2)
    assert paper.with_law() is paper and paper.law == PathFollowingLaw()
    assert paper.with_law("smooth").law == SmoothSigmaLaw(DEFAULT_DELTA)
    assert smooth.with_law("smooth").law == SmoothSigmaLaw(0.2)   # keeps its delta
    assert smooth.with_law(delta=0.3).law == SmoothSigmaLaw(0.3)  # keeps its sigma
    assert smooth.with_law("paper").law == PathFollowingLaw()
    assert smooth.with_law("paper").robots == paper.robots
    with pytest.raises(GainsError, match=r"gains.delta applies only to sigma = 'smooth', got "
                                         r"sigma = 'paper'"):
        paper.with_law(delta=0.1)
    with pytest.raises(GainsError, match=r"gains.sigma must be one of 'paper', 'smooth', got 'x'"):
        paper.with_law("x")
    with pytest.raises(GainsError, match=r"gains.delta must be < gains.eps0 = 0.5 .*got 0.5"):
        paper.with_law("smooth", 0.5)


def test_fleet_data_carries_and_checks_the_law():
    fleet = parse_scenario(_with_gains(sigma="smooth", delta=0.1)).fleet_data()
    assert fleet.as_dict()["law"] == {"sigma": "smooth", "delta": 0.1}
    assert default_scenario().fleet_data().as_dict()["law"] == {"sigma": "paper", "delta": None}
    with pytest.raises(GainsError, match=r"gains.delta must be < gains.eps0 = 0.05"):
        dataclasses.replace(fleet, gains=[1, 0.8, 1, 2, 0.05, 2, 1])
    with pytest.raises(ScenarioError, match=r"fleet.law must be a PathFollowingLaw"):
        dataclasses.replace(fleet, law=None)
    assert isinstance(FleetData(paths=[[0, 0, 0, 0, 1]], initial=[[0] * 7], gains=[1] * 7,
                                leader=[0.1, 0], neighbours=[[]], dt=0.1, steps=1).law,
                      PathFollowingLaw)


def test_law_options_and_label():
    assert law_options(SmoothSigmaLaw(0.05)) == {"sigma": "smooth", "delta": 0.05}
    assert law_options(PathFollowingLaw()) == {"sigma": "paper", "delta": None}
    assert "sigma = 'smooth', delta = 0.05 m" in law_label(SmoothSigmaLaw(0.05))
    assert "the paper's" in law_label(PathFollowingLaw())


# ------------------------------------------------------------------------------ the model
def test_robot_functions_are_cached_per_law_by_value():
    assert robot_functions(SmoothSigmaLaw(0.05)) is robot_functions(SmoothSigmaLaw(0.05))
    assert robot_functions() is robot_functions(PathFollowingLaw())
    assert robot_functions(SmoothSigmaLaw(0.05)) is not robot_functions()
    assert robot_functions(SmoothSigmaLaw(0.05)) is not robot_functions(SmoothSigmaLaw(0.1))
    with pytest.raises(TypeError, match="law must be a PathFollowingLaw"):
        robot_functions("cpf_gen_")  # type: ignore[arg-type]


def _torque(law: PathFollowingLaw, y_e) -> np.ndarray:
    return evaluate(law_function(law), x_e=0.0, y_e=y_e, psi_e=0.3, v=1.0, r=0.0, s=0.0,
                    F=0.0, c_c=0.5, k1=1.0, k2=0.8, k3=1.0, k4=2.0, eps0=0.5)["N"]


def test_smooth_torque_is_continuous_where_the_papers_jumps():
    y_e = np.array([-1e-12, 0.0, 1e-12])
    paper, smooth = _torque(PathFollowingLaw(), y_e), _torque(SmoothSigmaLaw(0.05), y_e)
    print("N at y_e = -1e-12, 0, 1e-12: paper", paper, "smooth", smooth)
    np.testing.assert_allclose(paper, [-0.935, -0.376, 0.183], atol=1e-3)  # the jump
    assert np.ptp(smooth) < 1e-9
    # the two laws agree where the smoothing no longer matters (|y_e| >> delta) only roughly
    far = np.array([-50.0, 50.0])
    np.testing.assert_allclose(_torque(SmoothSigmaLaw(0.05), far),
                               _torque(PathFollowingLaw(), far), rtol=0.05, atol=1e-3)


@pytest.mark.parametrize("y_e", [0.0, 1e-12, -1e-12, 1e150, -1e300])
@pytest.mark.parametrize("v", [0.0, 1.0, -1.0])
def test_smooth_robot_model_has_no_nan(y_e, v):
    f = robot_functions(SmoothSigmaLaw(0.05))
    for path in ([0, 0, 0, 0, 1], [0, 0, 0, 0.5, 2]):
        out = f["controller"]([0.0, y_e, 0.0, v, 0.0, 0.0, 0.0], path, [1, 1.0, 1, 2, 0.5, 2, 1],
                              [0.1, 0], 0.0)
        assert all(np.all(np.isfinite(np.asarray(o))) for o in out), (y_e, v, path)


# ------------------------------------------------------------------------------ simulation
@pytest.fixture(scope="module")
def crossing_runs(build_cache):
    scenario = parse_scenario(_with_gains(sigma="smooth", delta=0.05), name="crossing")
    return {backend: simulate(scenario, backend=backend, cache=build_cache)
            for backend in ("c", "casadi")}


def test_both_backends_run_the_smooth_law(crossing_runs, build_cache):
    c, ref = crossing_runs["c"], crossing_runs["casadi"]
    y_e = c.series("y_e")[:, 0]
    assert np.any(y_e < 0) and np.any(y_e > 0)  # the run crosses the path
    worst = max(float(np.max(np.abs(getattr(c, k) - getattr(ref, k))))
                for k in ("states", "controls", "diagnostics"))
    assert worst <= 1e-11, worst
    # the paper's law gives another trajectory: the backends really used the smooth one
    paper = simulate(dataclasses.replace(c.scenario, law=PathFollowingLaw()), backend="c",
                     cache=build_cache)
    assert np.max(np.abs(paper.states - c.states)) > 1e-3
    assert c.summary()["law"] == {"sigma": "smooth", "delta": 0.05}
    assert paper.summary()["law"] == {"sigma": "paper", "delta": None}


def test_lyapunov_series_uses_the_scenarios_law(crossing_runs):
    from cpfkit.reports.trajectory import format_summary
    from cpfkit.simulation.metrics import lyapunov_series

    result = crossing_runs["casadi"]
    series = result.lyapunov()
    g = result.scenario.gains.as_dict()
    curvature = np.zeros(1)
    args = (result.states, result.controls, result.diagnostics, curvature, g)
    np.testing.assert_array_equal(series.V, lyapunov_series(*args, SmoothSigmaLaw(0.05)).V)
    paper = lyapunov_series(*args)
    assert np.max(np.abs(paper.V - series.V)) > 1e-4  # the paper's sigma gives another V
    assert np.all(np.isfinite(series.V)) and np.all(np.isfinite(series.V2))
    assert "sigma smooth (delta 0.05 m)" in format_summary(result.summary())
