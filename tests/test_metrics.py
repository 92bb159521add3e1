"""Settling time, actuator peaks and the Lyapunov functions along a trajectory."""

from __future__ import annotations

import numpy as np
import pytest

from cpfkit.simulation.metrics import Peak, peak_abs, settling_time
from cpfkit.simulation.scenario import default_scenario
from cpfkit.simulation.simulate import simulate


@pytest.fixture(scope="module")
def paper(build_cache):
    return simulate(default_scenario(), backend="c", cache=build_cache)


@pytest.mark.parametrize(("errors", "expected"), [
    ([[0.0], [0.0], [0.0]], 0.0),                 # below from the start
    ([[1.0], [1e-3], [9e-4]], 2.0),               # 1e-3 is not below 1e-3
    ([[1.0], [1e-4], [2e-3], [0.0]], 3.0),        # a late excursion resets the clock
    ([[0.0], [0.0], [5e-3]], None),               # not below at the end: not settled
    ([[0.0], [np.nan], [0.0]], 2.0),              # NaN counts as above
    ([[0.0, 0.0], [0.0, 2.0], [0.0, 0.0]], 2.0),  # every column counts
])
def test_settling_time(errors, expected):
    errors = np.array(errors)
    assert settling_time(np.arange(errors.shape[0], dtype=float), errors) == expected


def test_settling_time_of_no_samples_is_none():
    assert settling_time(np.zeros(0), np.zeros((0, 2))) is None


def test_convergence_needs_a_hold_at_the_end(paper):
    settling = paper.summary()["settling"]
    assert settling["hold"] == pytest.approx(20.0) and settling["converged"]
    late = paper.summary(hold_fraction=0.9)
    assert late["settling"]["time"] == settling["time"] and not late["settling"]["converged"]
    from cpfkit.reports.trajectory import settling_text

    assert settling_text(late).startswith("NOT converged: every error is below 0.001 only from "
                                          f"t = {settling['time']:g} s, less than the hold of "
                                          "180 s before the end")


def test_the_summary_has_speeds_and_the_spread_of_xi(paper):
    s = paper.summary()
    assert s["final_speeds"] == paper.series("v")[-1].tolist()
    xi = paper.series("xi")[-1]
    assert s["final_errors"]["xi_spread"] == float(xi.max() - xi.min())


def test_peaks_take_the_magnitude_and_its_first_time():
    t = np.array([0.0, 0.5, 1.0])
    assert peak_abs(t, np.array([[-2.0], [1.0], [2.0]])) == (Peak(2.0, 0.0),)


def test_default_scenario_reaches_the_paper_targets(paper):
    """Acceptance: at the end, coordination and path errors below 1e-6, speeds at R_i v_L."""
    s = paper.summary()
    assert s["final_errors"]["max_abs_coordination_error"] < 1e-6
    assert max(abs(y) for y in s["final_errors"]["y_e"]) < 1e-6
    np.testing.assert_allclose(paper.series("v")[-1], [0.2, 0.3, 0.4], rtol=0, atol=1e-6)
    assert s["speed_targets"] == pytest.approx([0.2, 0.3, 0.4], abs=1e-15)
    assert s["settling"]["converged"] and 0 < s["settling"]["time"] < 100
    assert s["speed_crossings"] == []


def test_the_settling_time_is_the_last_time_some_error_was_large(paper):
    labels, errors = paper.error_signals()
    assert len(labels) == 4 * 3 + 3 and labels[-1] == "xi_3-xi_1"
    t_s = paper.settling_time()
    k = round(t_s / paper.dt)
    assert np.max(np.abs(errors[k:])) < 1e-3 <= np.max(np.abs(errors[k - 1]))


def test_peaks_in_the_summary_are_those_of_the_series(paper):
    peaks = paper.summary()["peaks"]
    for name in ("F", "N"):
        values = np.abs(paper.series(name))
        assert [p["value"] for p in peaks[name]] == values.max(axis=0).tolist()
        assert [p["robot"] for p in peaks[name]] == [1, 2, 3]


def test_lyapunov_v_matches_the_printed_asin_form_of_sigma(paper):
    """V of (5) with sigma typed from Proposition 1, independently of the law's atan2 form."""
    g = paper.scenario.gains
    x_e, y_e, psi_e, v = (paper.series(k) for k in ("x_e", "y_e", "psi_e", "v"))
    sigma = -np.sign(v) * np.arcsin(g.k2 * y_e / (np.abs(y_e) + g.eps0))
    expected = 0.5 * (x_e**2 + y_e**2 + (psi_e - sigma) ** 2)
    np.testing.assert_allclose(paper.lyapunov().V, expected, rtol=1e-12, atol=1e-300)


def test_v2_never_increases_while_the_speeds_keep_their_sign(paper):
    """(6) with the torque (3): dV2/dt = (6) - k4 (r - phi)^2 <= 0, seen along the RK4 run."""
    series = paper.lyapunov()
    assert not paper.crossings
    assert np.all(series.V2 >= series.V)
    assert np.max(np.diff(series.V2, axis=0)) <= 1e-18  # rounding once V2 is ~1e-21
    assert np.max(np.diff(series.V, axis=0)) > 0  # V alone is not monotone (r != phi)
    assert not series.V.flags.writeable and not series.V2.flags.writeable
