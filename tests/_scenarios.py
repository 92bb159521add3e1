"""Scenarios and a reference integrator shared by the simulator and smooth-sigma tests."""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from cpfkit.simulation.backends import casadi_fleet_rate
from cpfkit.symbolic.robot import STATE_NAMES


def crossing_toml(delta: float) -> str:
    """One robot below a line, heading across it (y_e changes sign), with the smooth sigma."""
    return f"""\
[leader]
speed = 0.5
[gains]
sigma = "smooth"
delta = {delta!r}
[graph]
edges = []
[[robots]]
path = {{ type = "line", point = [0.0, 0.0], heading = 0.0 }}
initial = {{ x = 0.0, y = -0.3, psi = 0.6, v = 1.0 }}
[simulation]
dt = 0.01
duration = 1.0
"""


#: One robot 0.3 m below a line (y_e = -0.3), heading 0.6 rad across it at 1 m/s; no
#: neighbours. y_e crosses 0 once, near t = 1 s, and v stays > 0.
CROSSING = {
    "leader": {"speed": 0.5},
    "graph": {"edges": []},
    "robots": [{"path": {"type": "line", "point": [0.0, 0.0], "heading": 0.0},
                "initial": {"x": 0.0, "y": -0.3, "psi": 0.6, "v": 1.0}}],
    "simulation": {"dt": 0.01, "duration": 2.0},
}


def reference_final(scenario, tol: float) -> np.ndarray:
    """The final fleet state of ``scenario`` by solve_ivp (DOP853, rtol = atol = ``tol``)."""
    fleet = scenario.fleet_data()
    rate = casadi_fleet_rate(fleet)

    def f(t, y):
        return np.asarray(rate(y.reshape(fleet.n, len(STATE_NAMES)).T)).T.ravel()

    sol = solve_ivp(f, (0.0, scenario.duration), fleet.initial.ravel(), method="DOP853",
                    rtol=tol, atol=tol)
    assert sol.success
    return sol.y[:, -1].reshape(fleet.n, len(STATE_NAMES))


def rk4_error_ratios(scenario, tol: float, cache) -> tuple[dict[float, float], list[float]]:
    """Final-state errors of the C backend at dt = 0.1, 0.05, 0.025 against
    :func:`reference_final` (``tol``), and the ratios of successive errors (16 for RK4)."""
    from cpfkit.simulation.simulate import simulate

    ref = reference_final(scenario, tol)
    errors = {dt: float(np.max(np.abs(simulate(scenario.with_time(dt=dt), backend="c",
                                               cache=cache).states[-1] - ref)))
              for dt in (0.1, 0.05, 0.025)}
    return errors, [errors[0.1] / errors[0.05], errors[0.05] / errors[0.025]]
