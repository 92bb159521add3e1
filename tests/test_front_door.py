"""``import cpfkit``: one light import, keyword construction, results with repr, plot, to_pandas."""

from __future__ import annotations

import subprocess
import sys
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

import cpfkit as cpf
from cpfkit.simulation.scenario import parse_scenario_text

CURATED = {"Gains", "CoordinationGains", "Digraph", "Line", "Circle", "Robot", "Scenario",
           "default_scenario", "load_scenario", "simulate", "eigen_report", "run_claims",
           "generate_package", "run", "CpfkitError", "GainsError", "GraphError", "ScenarioError",
           "CodegenError"}


def test_import_loads_neither_casadi_sympy_nor_matplotlib():
    out = subprocess.run([sys.executable, "-X", "importtime", "-c", "import cpfkit"],
                         capture_output=True, text=True, check=True)
    modules = {line.split("|")[-1].strip().split(".")[0] for line in out.stderr.splitlines()
               if line.startswith("import time:")}
    assert "cpfkit" in modules
    assert not modules & {"casadi", "sympy", "matplotlib", "numpy", "scipy", "mpmath"}


def test_the_curated_names_resolve():
    assert CURATED <= set(cpf.__all__) and "__version__" in cpf.__all__
    for name in cpf.__all__:
        assert getattr(cpf, name) is not None
    assert issubclass(cpf.ScenarioError, cpf.CpfkitError) and issubclass(cpf.GainsError,
                                                                          ValueError)
    assert set(dir(cpf)) == set(cpf.__all__)
    with pytest.raises(AttributeError, match=r"module 'cpfkit' has no attribute 'nope'"):
        cpf.nope


def test_keyword_construction_with_default_gains():
    robots = [cpf.Robot(cpf.Line(point=(0.0, y)), x=-1.0, y=y + 0.5, psi=0.1, v=0.4)
              for y in (0.0, 2.0)]
    scenario = cpf.Scenario(robots, [[1, 2], [2, 1]], leader_speed=0.5, duration=10.0)
    assert scenario.gains == cpf.Gains() and (scenario.coordination.a, scenario.coordination.b) \
        == (2.0, 1.0)
    assert isinstance(scenario.graph, cpf.Digraph)
    assert scenario.graph.edge_list() == [(1, 2), (2, 1)]
    assert scenario.robots[0].initial == (-1.0, 0.5, 0.1, 0.4, 0.0, 0.0, 0.0)
    assert (scenario.dt, scenario.steps) == (0.01, 1000)


def _one_robot():
    return [cpf.Robot(cpf.Line(), x=0, y=0, psi=0, v=1)]


@pytest.mark.parametrize(("build", "error", "message"), [
    (lambda: cpf.Robot("circle", x=0, y=0, psi=0, v=1), cpf.ScenarioError,
     r"^robot.path must be a Line, a Circle or a CurvePath, got 'circle'$"),
    (lambda: cpf.Robot(cpf.Line(), x=0, y=float("nan"), psi=0, v=1), cpf.ScenarioError,
     r"^robot.y must be finite, got nan$"),
    (lambda: cpf.Robot(cpf.Line(), x=0, y=0, psi=0), TypeError,
     r"missing 1 required keyword-only argument: 'v'"),
    (lambda: cpf.Scenario([*_one_robot(), object()], []), cpf.ScenarioError,
     r"^robots\[1\] must be a Robot, got <object object"),
    (lambda: cpf.Scenario([], []), cpf.ScenarioError,
     r"^robots must list at least one robot, got none$"),
    (lambda: cpf.Scenario(_one_robot(), [], gains={"k1": 1}), cpf.ScenarioError,
     r"^gains must be a Gains, got \{'k1': 1\}$"),
    (lambda: cpf.Scenario(_one_robot(), [], coordination=(2, 1)), cpf.ScenarioError,
     r"^coordination must be a CoordinationGains, got \(2, 1\)$"),
    (lambda: cpf.Scenario(_one_robot(), [], leader_speed=0), cpf.ScenarioError,
     r"^leader.speed must be > 0, got 0$"),
    (lambda: cpf.Scenario(_one_robot(), [[1, 2]]), cpf.GraphError, r"label 2"),
])
def test_bad_construction_names_the_field(build, error, message):
    with pytest.raises(error, match=message):
        build()


def test_scenario_files_keep_a_and_b_as_written():
    text = Path(cpf.__file__).parent / "simulation" / "scenarios" / "paper_section4.toml"
    source = text.read_text(encoding="utf-8").replace("b = 1.0", "b = 0.1")
    scenario = parse_scenario_text(source, "b0.1")
    assert scenario.coordination.b_exact == Fraction(1, 10)  # as `cpfkit eigen -b 0.1`
    assert scenario.gains.k2 == 0.8 and isinstance(scenario.gains.k2, float)
    bad = source.replace("radius = 3.0", "radius = -3.0")
    with pytest.raises(cpf.ScenarioError, match=r"^robots\[1\].path.radius must be > 0, got "
                                                r"-3.0$"):
        parse_scenario_text(bad, "bad")
    with pytest.raises(cpf.ScenarioError, match=r"gains.k1 must be finite, got inf"):
        parse_scenario_text(source.replace("k1 = 1.0", "k1 = inf"), "inf")


def test_eigen_report_takes_coordination_gains():
    g = cpf.Digraph.from_edges([[1, 2], [2, 3], [3, 1]])
    a = cpf.eigen_report(g, cpf.CoordinationGains(2, 1))
    b = cpf.eigen_report(g, 2, 1)
    assert a.condition17 == b.condition17 and a.spectral_abscissa == b.spectral_abscissa
    assert repr(a).startswith("<EigenReport n=3: coordinated; globally reachable [1, 2, 3]")
    assert a.plot().b_max.get_xdata()[0] == pytest.approx(8.0)
    with pytest.raises(cpf.GainsError, match=r"a CoordinationGains or a and b, got b = 1"):
        cpf.eigen_report(g, cpf.CoordinationGains(2, 1), 1)
    with pytest.raises(cpf.GainsError, match=r"needs the gain b"):
        cpf.eigen_report(g, 2)


@pytest.fixture(scope="module")
def short(build_cache):
    return cpf.simulate(cpf.default_scenario().with_time(duration=2.0), cache=build_cache)


def test_simulation_result_repr_and_table(short):
    text = repr(short)
    assert text.startswith("<SimulationResult 'built-in paper_section4.toml': 3 robots, 200 "
                           "steps of 0.01 s (c)")
    assert "not settled" in text and len(text) < 300
    names, table = short.table()
    assert names[:3] == ["t", "x_1", "y_1"] and table.shape == (201, 40)


def test_to_pandas_is_the_table(short):
    pd = pytest.importorskip("pandas")
    frame = short.to_pandas()
    names, table = short.table()
    assert isinstance(frame, pd.DataFrame) and list(frame.columns) == names
    np.testing.assert_array_equal(frame.to_numpy(), table)


def test_to_pandas_without_pandas_says_how_to_get_it(short, monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)
    with pytest.raises(ImportError, match=r'pip install "cpfkit\[pandas\]"'):
        short.to_pandas()


def test_generate_package_takes_a_scenario():
    scenario = cpf.default_scenario()
    assert cpf.generate_package(scenario).files == \
        cpf.generate_package(scenario.fleet_data()).files
    with pytest.raises(cpf.CodegenError, match=r"fleet must be a FleetData or a Scenario"):
        cpf.generate_package(42)
