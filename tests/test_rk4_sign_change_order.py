"""Observed order of the fixed-step RK4 on a run where y_e changes sign, for both sigmas.

The paper's sigma is only C^1 at y_e = 0, so the torque N = r_dot jumps when the
robot crosses its path: the step that straddles the crossing makes an O(h)
error whose size depends on where in the step the crossing falls, and RK4
drops to an erratic order near 1. The smooth sigma makes N smooth, and RK4
keeps its order 4. (``tests/test_simulation.py`` measures the order on a run
without a crossing.)
"""

from __future__ import annotations

import numpy as np
import pytest

from cpfkit.simulation.scenario import parse_scenario
from cpfkit.simulation.simulate import simulate
from tests._scenarios import CROSSING, reference_final

# CROSSING: y_e crosses 0 once, at t = 0.996 s (paper) and 1.010 s (smooth).
STEPS = (0.1, 0.05, 0.025, 0.0125, 0.00625)

# Measured (CasADi backend; the C backend gives the same digits), max |error| of the final
# state against solve_ivp (DOP853, rtol = atol = 1e-13) at the steps above:
#   smooth (delta = 0.05): 2.87e-6, 1.66e-7, 9.93e-9, 6.08e-10, 3.76e-11
#       orders log2(e(h)/e(h/2)) = 4.11, 4.06, 4.03, 4.02; least-squares slope 4.05
#   paper:                 3.90e-4, 1.30e-4, 4.19e-7, 6.59e-5, 3.40e-5
#       orders = 1.58, 8.28, -7.30, 0.95; least-squares slope 0.80
# The reference is good to ~1e-12 for both: splitting it at the crossing (an event at
# y_e = 0) moves it by 1.4e-12 (paper) and 8e-15 (smooth).


def _errors(sigma: str) -> np.ndarray:
    scenario = parse_scenario(CROSSING, name="crossing").with_law(sigma)
    ref = reference_final(scenario, 1e-13)
    errors = []
    for dt in STEPS:
        run = simulate(scenario.with_time(dt=dt), backend="casadi")
        y_e = run.series("y_e")[:, 0]
        assert y_e[0] < 0 < y_e[-1] and np.sum(np.diff(np.sign(y_e)) != 0) == 1
        assert run.series("v").min() > 0
        errors.append(float(np.max(np.abs(run.states[-1] - ref))))
    return np.array(errors)


@pytest.fixture(scope="module")
def errors():
    return {sigma: _errors(sigma) for sigma in ("paper", "smooth")}


def _orders(e: np.ndarray) -> np.ndarray:
    return np.log2(e[:-1] / e[1:])


def _slope(e: np.ndarray) -> float:
    return float(np.polyfit(np.log(STEPS), np.log(e), 1)[0])


def test_smooth_sigma_keeps_fourth_order_across_y_e_0(errors):
    e = errors["smooth"]
    print("smooth: errors", e, "orders", _orders(e), "slope", _slope(e))
    assert e[-1] > 1e-11  # well above the reference's own error (~1e-14 here)
    assert np.all(_orders(e) >= 3.7) and np.all(_orders(e) <= 4.5)
    assert 3.8 <= _slope(e) <= 4.3


def test_paper_sigma_loses_the_order_when_y_e_crosses_0(errors):
    paper, smooth = errors["paper"], errors["smooth"]
    print("paper: errors", paper, "orders", _orders(paper), "slope", _slope(paper))
    assert _slope(paper) <= 2.0  # measured 0.80, against 4.05 for the smooth sigma
    assert _slope(smooth) - _slope(paper) >= 2.0
    # halving the step from 0.0125 to 0.00625 s gains a factor near 2, not 16
    assert _orders(paper)[-1] <= 2.0
    assert np.all(paper[-2:] >= 1e4 * smooth[-2:])  # measured 1e5 and 9e5 times larger
