"""Fixed-step RK4 simulation: C against CasADi, observed order, v = 0 crossings, results."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cpfkit.codegen import build as build_module
from cpfkit.codegen.build import build_library
from cpfkit.errors import CodegenError, ScenarioError
from cpfkit.simulation.backends import DivergenceError, laplacian_rows
from cpfkit.simulation.scenario import default_scenario, parse_scenario
from cpfkit.simulation.simulate import SpeedCrossing, simulate, speed_crossings
from tests._scenarios import reference_final, rk4_error_ratios

#: Order test: lines and a circle, speeds > 0 and no sign change of y_e on [0, 1.6] s
#: (phi_dot has |y_e| terms whose derivative jumps at y_e = 0, which would cap the order).
ORDER_DOC = {
    "leader": {"speed": 0.5},
    "graph": {"edges": [[1, 2], [2, 3], [3, 1]]},
    "robots": [
        {"path": {"type": "line", "point": [0.0, 0.0], "heading": 0.0},
         "initial": {"x": -1.0, "y": -2.0, "psi": 0.3, "v": 0.6}},
        {"path": {"type": "line", "point": [0.0, 2.0], "heading": 0.0},
         "initial": {"x": 0.5, "y": 0.5, "psi": 0.0, "v": 0.4}},
        {"path": {"type": "circle", "center": [0.0, 0.0], "radius": 6.0,
                  "start_angle": -1.5707963267948966},
         "initial": {"x": 0.0, "y": -9.0, "psi": -0.5, "v": 1.0}},
    ],
    "simulation": {"dt": 0.1, "duration": 1.6},
}

#: A robot that starts backwards: v crosses 0 once, upwards.
CROSSING_DOC = {
    "leader": {"speed": 0.5},
    "graph": {"edges": []},
    "robots": [{"path": {"type": "line", "point": [0.0, 0.0], "heading": 0.0},
                "initial": {"x": 0.0, "y": 0.5, "psi": 0.0, "v": -0.4}}],
    "simulation": {"dt": 0.01, "duration": 5.0},
}


@pytest.fixture(scope="module")
def paper_runs(build_cache):
    scenario = default_scenario()
    return simulate(scenario, backend="c", cache=build_cache), simulate(scenario, backend="casadi")


def test_c_and_casadi_agree_on_the_default_scenario(paper_runs):
    c, ref = paper_runs
    assert c.t.size == 20001
    worst = max(float(np.max(np.abs(getattr(c, k) - getattr(ref, k))))
                for k in ("states", "controls", "diagnostics"))
    print("max |C - CasADi| over the 200 s trajectory:", worst)
    assert worst <= 1e-9
    assert np.all(np.isfinite(c.states)) and np.all(np.isfinite(c.controls))


def test_default_scenario_converges_and_stays_positive(paper_runs):
    c, _ = paper_runs
    summary = c.summary()
    assert summary["final_errors"]["max_abs_path_error"] < 1e-6
    assert summary["final_errors"]["max_abs_coordination_error"] < 1e-6
    assert c.crossings == () and summary["speed_crossings"] == []
    np.testing.assert_allclose(c.series("v")[-1], [0.2, 0.3, 0.4], atol=1e-6)  # R_i v_L


def test_comparison_detects_a_different_model(build_cache):
    """Mutation: another gain must move the trajectory far beyond 1e-9."""
    scenario = default_scenario().with_time(duration=5.0)
    other = dataclasses.replace(scenario, gains=dataclasses.replace(scenario.gains, k1=1.01))
    a = simulate(scenario, backend="c", cache=build_cache)
    b = simulate(other, backend="casadi")
    assert np.max(np.abs(a.states - b.states)) > 1e-6


def test_rk4_observed_order_is_four(build_cache):
    scenario = parse_scenario(ORDER_DOC, name="order")
    fine = simulate(scenario.with_time(dt=0.01), backend="c", cache=build_cache)
    assert fine.series("v").min() > 0  # speeds stay positive
    y_e = fine.series("y_e")
    assert np.all(np.sign(y_e) == np.sign(y_e[0]))  # no y_e = 0 crossing
    errors, ratios = rk4_error_ratios(scenario, 1e-12, build_cache)
    print("RK4 errors vs solve_ivp:", errors, "ratios:", ratios)
    assert errors[0.025] > 1e-9  # well above the reference's own error
    for ratio in ratios:
        assert 12 <= ratio <= 20


def test_order_check_can_fail(build_cache):
    """Mutation: holding lxi over a step (per-robot RK4) is not RK4 of the fleet."""
    import ctypes

    from cpfkit.codegen.binding import load_library

    scenario = parse_scenario(ORDER_DOC, name="order")
    lib = load_library(build_library("double", cache=build_cache), "double")
    ref = reference_final(scenario, 1e-12)

    def held(dt):
        fleet = scenario.with_time(dt=dt).fleet_data()
        x = [lib.State(*row) for row in fleet.initial]
        paths = [lib.Path(*row) for row in fleet.paths]
        gains, leader = lib.Gains(*fleet.gains), lib.Leader(*fleet.leader)
        for _ in range(fleet.steps):
            xi = np.array([lib.lib.cpf_xi(ctypes.byref(a), ctypes.byref(p))
                           for a, p in zip(x, paths, strict=True)])
            lxi = laplacian_rows(fleet, xi)
            nxt = [lib.State() for _ in x]
            for i in range(fleet.n):
                lib.lib.cpf_rk4_step(ctypes.byref(x[i]), ctypes.byref(paths[i]),
                                     ctypes.byref(gains), ctypes.byref(leader), lxi[i], dt,
                                     ctypes.byref(nxt[i]))
            x = nxt
        final = np.array([[getattr(s, f) for f, _ in s._fields_] for s in x])
        return float(np.max(np.abs(final - ref)))

    ratio = held(0.05) / held(0.025)
    assert not 12 <= ratio <= 20, ratio


def test_speed_crossing_is_detected_by_both_backends(build_cache):
    scenario = parse_scenario(CROSSING_DOC, name="crossing")
    for backend in ("c", "casadi"):
        result = simulate(scenario, backend=backend, cache=build_cache)
        assert len(result.crossings) == 1
        crossing = result.crossings[0]
        assert crossing.robot == 1 and crossing.direction == "up"
        v = result.series("v")[:, 0]
        k = int(np.flatnonzero(v > 0)[0])
        assert result.t[k - 1] <= crossing.time <= result.t[k]
        assert np.all(np.isfinite(result.controls))


def test_speed_crossings_cases():
    t = np.arange(5.0)
    v = np.array([[0.0, 1.0], [1.0, 0.0], [-1.0, -1.0], [-1.0, 1.0], [1.0, 1.0]])
    assert speed_crossings(t, v) == (
        SpeedCrossing(1, 0.0, "touch"), SpeedCrossing(2, 1.0, "touch"),
        SpeedCrossing(1, 1.5, "down"), SpeedCrossing(2, 2.5, "up"),
        SpeedCrossing(1, 3.5, "up"))
    assert speed_crossings(t, np.ones((5, 2))) == ()


def test_result_is_frozen_and_read_only(paper_runs):
    c, _ = paper_runs
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.backend = "x"  # type: ignore[misc]
    for name in ("t", "states", "controls", "diagnostics"):
        with pytest.raises(ValueError, match="read-only"):
            getattr(c, name)[0] = 0.0
    with pytest.raises(KeyError, match="unknown series"):
        c.series("nope")
    assert c.series("psi_e").shape == (20001, 3)


def test_unknown_backend_is_rejected():
    with pytest.raises(ScenarioError, match="backend must be one of"):
        simulate(default_scenario(), backend="fortran")  # type: ignore[arg-type]


def test_progress_is_reported(build_cache):
    calls = []
    simulate(default_scenario().with_time(duration=50.0), backend="c", cache=build_cache,
             progress=lambda done, total: calls.append((done, total)))
    assert calls[-1] == (5000, 5000)
    assert [d for d, _ in calls] == sorted(d for d, _ in calls) and len(calls) >= 2


def test_divergence_is_an_error_not_nan(build_cache):
    doc = {**CROSSING_DOC,
           "robots": [{"path": {"type": "circle", "center": [0.0, 0.0], "radius": 1.0},
                       "initial": {"x": 0.0, "y": -1e6, "psi": 3.0, "v": 1.0}}],
           "simulation": {"dt": 0.1, "duration": 10.0}}
    scenario = parse_scenario(doc, name="far")
    for backend in ("c", "casadi"):
        with pytest.raises(DivergenceError, match="integration diverged"):
            simulate(scenario, backend=backend, cache=build_cache)


def test_build_cache_is_reused_and_keyed(tmp_path):
    cache = tmp_path  # a fresh cache: the first build is a miss, the second a hit
    first = build_library("double", cache=cache)
    mtime = first.stat().st_mtime_ns
    assert build_library("double", cache=cache) == first
    assert first.stat().st_mtime_ns == mtime
    assert build_library("double", cache=cache, extra_flags=["-DCPF_X=1"]) != first
    assert not [p for p in cache.iterdir() if p.name.startswith(".build-")]


def test_cache_dir_from_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("CPFKIT_CACHE_DIR", str(tmp_path / "c"))
    assert build_module.cache_dir() == tmp_path / "c"
    monkeypatch.delenv("CPFKIT_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "x"))
    assert build_module.cache_dir() == tmp_path / "x" / "cpfkit"


def test_compiler_failure_names_the_command(monkeypatch, tmp_path):
    monkeypatch.setenv("CC", "false")
    with pytest.raises(CodegenError, match=r"command failed .*false --version"):
        build_library("double", cache=tmp_path)
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    with pytest.raises(CodegenError, match="compiler not found"):
        build_library("double", cache=tmp_path)
    monkeypatch.setenv("CC", "gcc")
    with pytest.raises(CodegenError, match="error"):
        build_library("double", cache=tmp_path, extra_flags=["-DCPF_OK=("])


def test_trajectory_csv_reads_back_bit_exactly(paper_runs, tmp_path):
    from cpfkit.reports.trajectory import write_trajectory_csv

    c, _ = paper_runs
    path = write_trajectory_csv(c, tmp_path / "trajectory.csv")
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    np.testing.assert_array_equal(data, c.table()[1])
