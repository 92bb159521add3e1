"""Rates fitted to the tails of errors, and the rates the linearisations predict.

The acceptance test runs the default scenario and two other graphs (the complete
graph and a directed star) with the generated C: every prediction that the
linearisation governs must agree with the fitted rate within 10 %, and the rows
expected to be governed must be.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from cpfkit.coordination.gains import CoordinationGains
from cpfkit.graph.digraph import Digraph
from cpfkit.simulation.rates import (
    AGREEMENT,
    PredictedRate,
    compare_rates,
    fit_rate,
    predicted_rates,
    settled_norm,
    slowest_two,
    upper_hull,
)
from cpfkit.simulation.scenario import default_scenario
from cpfkit.simulation.simulate import simulate

T = np.linspace(0.0, 150.0, 15001)


# ------------------------------------------------------------------ fitting
@pytest.mark.parametrize("rate", [0.05, 0.4, 2.0])
def test_a_pure_exponential_gives_its_rate(rate):
    t = np.linspace(0, 60 / rate, 20001)
    fitted = fit_rate(t, 3.0 * np.exp(-rate * t))
    assert fitted.rate == pytest.approx(rate, rel=1e-6)
    assert fitted.decades >= 2


@pytest.mark.parametrize("omega", [0.3, 1.0, 4.0])
def test_an_oscillating_tail_is_fitted_through_its_peaks(omega):
    e = np.exp(-0.5 * T) * np.abs(np.cos(omega * T) + 0.3 * np.sin(omega * T))
    assert fit_rate(T, e).rate == pytest.approx(0.5, rel=0.02)


def test_a_faster_mode_that_starts_larger_is_outgrown():
    e = 1e3 * np.exp(-1.0 * T) + np.exp(-0.3 * T)
    assert fit_rate(T, e).rate == pytest.approx(0.3, rel=1e-3)


def test_the_floor_ends_the_tail():
    rng = np.random.default_rng(0)
    e = np.exp(-0.5 * T) + 1e-12 * (1 + rng.random(T.size))  # rounding noise at 1e-12
    fitted = fit_rate(T, e)
    assert fitted.rate == pytest.approx(0.5, rel=1e-3)
    assert fitted.window[1] < 60  # the tail stops before the noise


def test_an_offset_equilibrium_is_measured_from():
    # RK4's equilibrium sits 1e-11 off the path: the error is measured from it
    parts = np.column_stack([np.exp(-0.4 * T) * np.cos(T) + 1e-11, np.exp(-0.4 * T)])
    raw = np.sqrt(np.sum(parts ** 2, axis=1))
    settled = settled_norm(parts)
    assert settled.floor == pytest.approx(1e-11, rel=1e-6)
    assert fit_rate(T, *settled).window[1] > fit_rate(T, raw).window[1] + 5
    assert fit_rate(T, *settled).rate == pytest.approx(0.4, rel=0.01)


def test_rounding_steps_after_the_settled_state_is_taken_off_end_the_tail():
    # the settled state moves by rounding steps (xi near 50 has a ulp of 7e-15): after it
    # is taken off, a plateau stays that the raw floor bounds
    e = np.exp(-1.8 * T) + np.where(T < 60, 4e-13, 0.0) + 3e-13
    parts = np.column_stack([e])
    settled = settled_norm(parts)
    fitted = fit_rate(T, *settled)
    assert fitted.rate == pytest.approx(1.8, rel=0.02)  # the plateau is <= 1/10 at the end
    assert fitted.window[1] < 20
    blind = fit_rate(T, settled.values)  # without the raw floor the tail runs into the plateau
    assert blind.rate is None or blind.rate < 1.0


@pytest.mark.parametrize("error, fragment", [
    (np.exp(-0.001 * T), "never falls below 0.001"),
    (np.full(T.size, np.nan), "not finite"),
    (np.zeros(T.size), "0 throughout"),
    (np.where(T < 20, 1.0, 1e-3 * np.exp(-0.002 * (T - 20))), "too short to fit"),
])
def test_a_tail_that_cannot_be_fitted_says_why(error, fragment):
    fitted = fit_rate(T, error)
    assert fitted.rate is None and fragment in fitted.reason


def test_the_upper_hull_keeps_collinear_peaks_and_drops_points_below():
    x = np.arange(5.0)
    assert upper_hull(x, -x).tolist() == [0, 1, 2, 3, 4]  # collinear: every peak kept
    assert upper_hull(x, np.array([0.0, -2.0, -2.0, -3.0, -4.0])).tolist() == [0, 2, 3, 4]
    assert upper_hull(x, np.array([0.0, 5.0, 0.0, 5.0, 0.0])).tolist() == [0, 1, 3, 4]


def test_slowest_two_sees_defective_and_semisimple_repeats():
    assert slowest_two(np.array([-0.5 + 1j, -0.5 - 1j, -2.0])) == (0.5, 2.0)
    jordan = np.array([[-1.0, 1.0], [0.0, -1.0]])
    assert slowest_two(np.linalg.eigvals(jordan), jordan) == (1.0, 1.0)
    diagonal = np.diag([-1.0, -1.0, -3.0])
    assert slowest_two(np.diag(diagonal), diagonal) == (1.0, 3.0)


def test_a_loop_driven_at_its_own_rate_is_repeated():
    from cpfkit.simulation.rates import _combined

    assert _combined([PredictedRate(0.5, 1.0), PredictedRate(0.5, 2.0)]).next == 0.5
    assert _combined([PredictedRate(1.0, 2.0), PredictedRate(0.5, 0.7),
                      PredictedRate(0.5, 0.9)]).next == 0.7  # two drivers alike: not repeated


# ------------------------------------------------------------------ predictions
def test_the_predictions_are_the_linearisations():
    p = predicted_rates(default_scenario())
    assert [r.rate for r in p.path_following] == pytest.approx([0.367956, 0.584262, 0.885384],
                                                               abs=1e-6)
    assert p.coordination_loop.rate == pytest.approx(0.5)  # a = 2, b = 1 on (21)
    assert p.coordination.rate == pytest.approx(p.path_following[0].rate)


# ------------------------------------------------------------------ acceptance
COMPLETE = Digraph.from_edges([[1, 2], [2, 1], [2, 3], [3, 2], [1, 3], [3, 1]])
STAR = Digraph.from_edges([[2, 1], [3, 1]])
CASES = {
    # graph, (a, b), the rows that must be governed
    "default (21)": (None, None, {"path following, robot 1", "path following, robot 2",
                                  "coordination"}),
    "complete": (COMPLETE, (0.5, 1.0), {"path following, robot 1", "path following, robot 2",
                                        "coordination"}),
    "star": (STAR, (1.0, 0.2), {"path following, robot 1", "path following, robot 2",
                                "coordination"}),
}


@pytest.mark.parametrize("name", list(CASES))
def test_predicted_rates_agree_with_the_simulation(name, build_cache):
    graph, gains, governed = CASES[name]
    scenario = default_scenario()
    if graph is not None:
        scenario = dataclasses.replace(scenario, graph=graph,
                                       coordination=CoordinationGains(*gains))
    comparison = compare_rates(simulate(scenario, backend="c", cache=build_cache))
    rows = {r.error: r for r in comparison.rows}
    assert {e for e, r in rows.items() if r.governs} >= governed
    for row in comparison.rows:
        if row.governs:
            assert abs(row.relative) <= AGREEMENT, (row.error, row.predicted, row.fitted)
        else:
            assert row.note  # the reason is given
    assert comparison.agree


def test_the_coordination_loop_governs_when_it_is_the_slowest(build_cache):
    scenario = dataclasses.replace(default_scenario(), graph=COMPLETE,
                                   coordination=CoordinationGains(0.5, 1.0))
    comparison = compare_rates(simulate(scenario, backend="c", cache=build_cache))
    assert comparison.predicted.coordination.rate == pytest.approx(0.25)  # A_cl, not L1
    row = comparison.rows[-1]
    assert row.governs and abs(row.relative) < 0.05


def test_a_defective_coordination_eigenvalue_is_not_asked_to_agree(build_cache):
    chain = Digraph.from_edges([[2, 1], [3, 2]])  # L11 is a Jordan block
    scenario = dataclasses.replace(default_scenario(), graph=chain,
                                   coordination=CoordinationGains(1.0, 0.2))
    comparison = compare_rates(simulate(scenario, backend="c", cache=build_cache))
    row = comparison.rows[-1]
    assert not row.governs and "defective" in row.note
    assert row.fitted.rate < row.predicted.rate  # t^k e^(-rate t) decays slower


def test_no_nan_in_the_predictions_of_a_line_fleet():
    from cpfkit.simulation.scenario import Robot, Scenario
    from cpfkit.symbolic.path import Line

    robots = [Robot(Line(point=(0.0, y)), x=-1.0, y=y + 1.0, psi=0.0, v=0.5) for y in (0, 3)]
    p = predicted_rates(Scenario(robots, [[1, 2], [2, 1]], leader_speed=0.5))
    values = [r.rate for r in p.path_following] + [p.coordination_loop.rate]
    assert all(math.isfinite(v) and v > 0 for v in values)


def test_the_rate_figure_draws_each_error_its_fit_and_the_prediction(build_cache):
    from cpfkit.reports.rate_figure import OFFSET, plot_rates

    sim = simulate(default_scenario(), backend="c", cache=build_cache)
    comparison = compare_rates(sim)
    figure = plot_rates(sim, comparison)
    top, bottom = figure.axes
    assert top.get_yscale() == bottom.get_yscale() == "log"
    labels = [t.get_text() for t in top.get_legend().get_texts()]
    assert labels[0] == "robot 1: predicted 0.368, fitted 0.368"
    # per robot: the error, the fitted line and the predicted slope; then two legend keys
    assert len(top.get_lines()) == 3 * 3 + 2
    fit = top.get_lines()[1]
    row = comparison.rows[0]
    x, y = fit.get_data()
    assert x[0] == pytest.approx(row.fitted.window[0])
    assert y[0] == pytest.approx(OFFSET * row.fitted.start_level)
    assert y[-1] / y[0] == pytest.approx(math.exp(-row.fitted.rate * (x[-1] - x[0])))


def test_a_tail_after_a_long_zero_start_is_fitted():
    t = np.linspace(0, 200, 20001)
    e = np.where(t < 30, 0.0, np.exp(-0.3 * (t - 30)) * (1 - np.exp(-5 * (t - 30))))
    fitted = fit_rate(t, e)
    assert fitted.rate == pytest.approx(0.3, rel=1e-6) and fitted.window[0] > 30
