"""Scenario files: the built-in Section IV scenario and every validation branch."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from cpfkit.errors import GraphError, ScenarioError
from cpfkit.simulation.scenario import default_scenario, load_scenario, parse_scenario
from cpfkit.symbolic.path import Circle

GOOD = {
    "leader": {"speed": 0.1},
    "gains": {"k1": 1.0, "k2": 0.8, "k3": 1.0, "k4": 2.0, "eps0": 0.5, "a": 2.0, "b": 1.0},
    "graph": {"edges": [[1, 2], [2, 1]]},
    "robots": [
        {"path": {"type": "circle", "center": [0.0, 0.0], "radius": 2.0, "direction": "cw",
                  "start_angle": 0.5},
         "initial": {"x": 1.0, "y": 2.0, "psi": 0.1, "v": 0.2, "r": 0.3, "s": 0.4}},
        {"path": {"type": "line", "point": [0.0, 1.0], "heading": 0.2},
         "initial": {"x": 1.0, "y": 2.0, "psi": 0.1, "v": 0.2}},
    ],
    "simulation": {"dt": 0.01, "duration": 1.0},
}


def test_default_scenario_is_section_iv():
    s = default_scenario()
    assert s.n == 3
    assert all(isinstance(r.path, Circle) and r.path.direction == "ccw"
               and r.path.center == (0.0, 0.0) for r in s.robots)
    assert [r.path.radius for r in s.robots] == [2.0, 3.0, 4.0]
    # L of eq. (21), row i: +1 on the diagonal, -1 at the robot i listens to.
    np.testing.assert_array_equal(s.graph.laplacian(),
                                  [[1, -1, 0], [0, 1, -1], [-1, 0, 1]])
    assert (s.coordination.a, s.coordination.b, s.leader_speed) == (2.0, 1.0, 0.1)
    starts = {r.initial[:2] for r in s.robots}
    assert len(starts) == 1  # the same start point ...
    (x, y), = starts
    assert all(abs(math.hypot(x, y) - r.path.radius) > 0.5 for r in s.robots)  # ... off the paths
    assert s.dt == 0.01 and s.duration == 200.0


def test_parse_and_load_round_trip(tmp_path):
    s = parse_scenario(copy.deepcopy(GOOD))
    assert s.robots[1].initial == (1.0, 2.0, 0.1, 0.2, 0.0, 0.0, 0.0)  # r, s default to 0
    assert s.robots[0].path.direction == "cw" and s.steps == 100
    assert s.neighbours() == ((1,), (0,))
    f = tmp_path / "s.toml"
    f.write_text("""
[leader]
speed = 0.1
[graph]
edges = [[1, 2], [2, 1]]
[[robots]]
path = { type = "line", point = [0.0, 0.0], heading = 0.0 }
initial = { x = 0.0, y = 1.0, psi = 0.0, v = 1 }
[[robots]]
path = { type = "circle", center = [0, 0], radius = 3 }
initial = { x = 0.0, y = 1.0, psi = 0.0, v = 1 }
[simulation]
dt = 0.1
duration = 2
""")
    loaded = load_scenario(f)
    assert loaded.gains.k2 == 0.8 and loaded.coordination.a == 2.0  # documented defaults
    assert loaded.robots[1].path.direction == "ccw" and loaded.robots[1].path.start_angle == 0
    assert loaded.name == str(f)
    assert load_scenario(None) == default_scenario()


def _mutate(path, value):
    doc = copy.deepcopy(GOOD)
    *head, last = path
    node = doc
    for key in head:
        node = node[key]
    if value is KeyError:
        del node[last]
    else:
        node[last] = value
    return doc


@pytest.mark.parametrize(("path", "value", "match"), [
    (("extra",), 1, r"^extra is not a known key"),
    (("leader", "speed2"), 1, r"leader.speed2 is not a known key"),
    (("leader", "speed"), KeyError, r"leader.speed is required"),
    (("leader", "speed"), "fast", r"leader.speed must be a number, got 'fast'"),
    (("leader", "speed"), True, r"leader.speed must be a number, got True"),
    (("leader", "speed"), 0.0, r"leader.speed must be > 0"),
    (("leader",), 3, r"leader must be a table"),
    (("gains", "k5"), 1.0, r"gains.k5 is not a known key"),
    (("gains", "k2"), 1.5, r"gains.k2 must be in \(0, 1\], got 1.5"),
    (("gains", "k1"), -1.0, r"gains.k1 must be > 0"),
    (("gains", "a"), 0, r"gains.a must be > 0"),
    (("gains", "b"), [1], r"gains.b must be a number"),
    (("graph", "edges"), [[1, 3]], r"graph.edges\[0\] label 3 out of range 1..2"),
    (("graph", "edges"), [[1, 2, 1]], r"graph.edges\[0\] must be a pair of integer labels"),
    (("graph", "edges"), [[1, 1.0]], r"graph.edges\[0\] must be a pair of integer labels"),
    (("graph", "edges"), "1-2", r"graph.edges must be a list of pairs"),
    (("graph", "weights"), [1], r"graph.weights is not a known key"),
    (("graph", "edges"), [[1, 1]], r"graph.edges\[0\] is a self-loop"),
    (("robots",), [], r"robots must be a non-empty array"),
    (("robots", 0, "colour"), "red", r"robots\[0\].colour is not a known key"),
    (("robots", 0, "path", "radius"), -3.0, r"robots\[0\].path.radius must be > 0, got -3.0"),
    (("robots", 0, "path", "radius"), KeyError, r"robots\[0\].path.radius is required"),
    (("robots", 0, "path", "direction"), "left",
     r"robots\[0\].path.direction must be \"ccw\" or \"cw\""),
    (("robots", 0, "path", "center"), [0.0], r"robots\[0\].path.center must be a pair"),
    (("robots", 0, "path", "center"), [0.0, "a"], r"robots\[0\].path.center\[1\] must be"),
    (("robots", 0, "path", "type"), "spline",
     r"robots\[0\].path.type must be one of 'circle', 'line', 'waypoints', 'bspline', "
     r"'composite'"),
    (("robots", 0, "path", "heading"), 0.0, r"robots\[0\].path.heading is not a known key"),
    (("robots", 1, "path", "heading"), KeyError, r"robots\[1\].path.heading is required"),
    (("robots", 1, "path", "heading"), float("inf"), r"robots\[1\].path.heading must be finite"),
    (("robots", 1, "initial", "x"), KeyError, r"robots\[1\].initial.x is required"),
    (("robots", 1, "initial", "w"), 1.0, r"robots\[1\].initial.w is not a known key"),
    (("robots", 1, "initial", "v"), float("nan"), r"robots\[1\].initial.v must be finite"),
    (("simulation", "dt"), 0.0, r"simulation.dt must be > 0"),
    (("simulation", "dt"), 0.3, r"simulation.duration must be a whole number of steps"),
    (("simulation", "duration"), 1e7, r"simulation.duration / simulation.dt must be <="),
    (("simulation", "steps"), 3, r"simulation.steps is not a known key"),
])
def test_invalid_scenarios_name_the_key(path, value, match):
    doc = _mutate(path, value)
    error = GraphError if "out of range" in match or "self-loop" in match \
        else ScenarioError
    with pytest.raises(error, match=match):
        parse_scenario(doc)


def test_missing_section_and_bad_files(tmp_path):
    doc = copy.deepcopy(GOOD)
    del doc["simulation"]
    with pytest.raises(ScenarioError, match=r"^simulation is required"):
        parse_scenario(doc)
    bad = tmp_path / "bad.toml"
    bad.write_text("[leader\nspeed = 1")
    with pytest.raises(ScenarioError, match="is not valid TOML"):
        load_scenario(bad)
    with pytest.raises(ScenarioError, match="cannot read scenario"):
        load_scenario(tmp_path / "missing.toml")


def test_with_time_validates():
    s = default_scenario()
    assert s.with_time(dt=0.02).steps == 10000
    assert s.with_time(duration=1.0).steps == 100
    with pytest.raises(ScenarioError, match=r"simulation\.dt must be > 0"):
        s.with_time(dt=-1.0)
