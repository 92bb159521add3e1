"""The CasADi fixed-step RK4 integrator of a fleet (the reference), and what both backends share.

It and the generated C (:mod:`cpfkit.simulation.c_backend`) integrate the same
per-robot Functions of :mod:`cpfkit.symbolic.robot`
with classical RK4, evaluating each stage for all robots before the next, so
that every robot sees its neighbours' xi at the same stage. The C backend runs
the fleet driver of ``cpf.c`` through ctypes; the CasADi backend builds one
fleet step from ``rhs.map(n)`` and :func:`~cpfkit.symbolic.robot.rk4_step` and
runs it with ``mapaccum``. Both use the law of the fleet (``FleetData.law``:
the paper's sigma or the smooth one). This module does not depend on
:mod:`cpfkit.codegen`.
"""

from __future__ import annotations

from collections.abc import Callable

import casadi as ca
import numpy as np

import cpfkit.symbolic.fleet as fleet_model
from cpfkit.errors import CpfkitError
from cpfkit.limits import CHUNK
from cpfkit.symbolic.backend import CASADI
from cpfkit.symbolic.coordination_law import CoordinationLaw
from cpfkit.symbolic.fleet import FleetData
from cpfkit.symbolic.robot import (
    CONTROL_NAMES,
    DIAGNOSTIC_NAMES,
    STATE_NAMES,
    rk4_step,
    robot_functions,
)

__all__ = ["CHUNK", "DivergenceError", "Progress", "casadi_fleet_rate", "casadi_fleet_step",
           "check_finite", "laplacian_rows", "run_casadi"]

Progress = Callable[[int, int], None]
_LAW = CoordinationLaw()
#: Entries of one robot's state, control and diagnostics vectors.
_STATE, _CONTROLS, _DIAGNOSTICS = len(STATE_NAMES), len(CONTROL_NAMES), len(DIAGNOSTIC_NAMES)


class DivergenceError(CpfkitError, ArithmeticError):
    """The fixed-step integration left the finite numbers (step too large for the dynamics)."""


def check_finite(states: np.ndarray, first: int, dt: float) -> None:
    bad = ~np.all(np.isfinite(states.reshape(states.shape[0], -1)), axis=1)
    if bad.any():
        k = first + int(np.argmax(bad))
        robots = np.flatnonzero(~np.all(np.isfinite(states[k - first]), axis=1)) + 1
        raise DivergenceError(
            f"integration diverged: state of robot(s) {robots.tolist()} not finite at "
            f"t = {k * dt:.6g} s (step {k}); reduce simulation.dt (far from a circle of "
            f"radius R, s_dot ~ k3 x_e turns the path frame at ~ k3 |x_e| / R rad/s)")


def laplacian_rows(fleet: FleetData, xi: np.ndarray) -> np.ndarray:
    """``(L xi)_i`` for every robot, xi of shape (..., n); :meth:`CoordinationLaw.laplacian_row`."""
    rows = [_LAW.laplacian_row(xi[..., i], [xi[..., j] for j in fleet.neighbours[i]], CASADI)
            for i in range(fleet.n)]
    return np.stack([np.broadcast_to(np.asarray(r, dtype=float), xi.shape[:-1]) for r in rows],
                    axis=-1)


def casadi_fleet_rate(fleet: FleetData) -> ca.Function:
    """Time derivative of the coupled fleet as a CasADi Function ``X[7 x n] -> X_dot``.

    The fleet's model itself is :func:`cpfkit.symbolic.fleet.casadi_fleet_rate` (looked up
    at each call, so claim C6 and the simulator run one and the same function).
    """
    return fleet_model.casadi_fleet_rate(fleet)


def casadi_fleet_step(fleet: FleetData) -> ca.Function:
    """One RK4 step of the coupled fleet as a CasADi Function ``(X[7 x n], h) -> X+``."""
    rate = casadi_fleet_rate(fleet)
    X = ca.MX.sym("X", _STATE, fleet.n)
    h = ca.MX.sym("h")
    return ca.Function("cpf_fleet_step", [X, h], [rk4_step(rate, X, h)], ["X", "h"], ["next"])


def _outputs_casadi(fleet: FleetData, states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    funcs = robot_functions(fleet.law, family=fleet.family)
    count, n = states.shape[:2]
    xi = np.asarray(funcs["xi"].map(count * n)(states.reshape(-1, _STATE).T,
                                               np.tile(fleet.paths.T, count))).reshape(count, n)
    lxi = laplacian_rows(fleet, xi).reshape(1, -1)
    f = funcs["controller"].map(count * n)
    control, diag = f(states.reshape(-1, _STATE).T, np.tile(fleet.paths.T, count),
                      fleet.gains, fleet.leader, lxi)
    return (np.asarray(control).T.reshape(count, n, _CONTROLS),
            np.asarray(diag).T.reshape(count, n, _DIAGNOSTICS))


def run_casadi(fleet: FleetData, progress: Progress | None = None
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Integrate with CasADi; returns states (K+1, n, 7), controls, diagnostics.

    Raises
    ------
    DivergenceError
        If a state becomes inf or NaN.
    """
    step = casadi_fleet_step(fleet)
    total = fleet.steps
    states = np.empty((total + 1, fleet.n, _STATE))
    states[0] = fleet.initial
    accumulators: dict[int, ca.Function] = {}
    done = 0
    while done < total:
        m = min(CHUNK, total - done)
        if m not in accumulators:
            accumulators[m] = step.mapaccum("cpf_fleet_run", m)
        out = np.asarray(accumulators[m](states[done].T, np.full((1, m), fleet.dt)))
        states[done + 1:done + 1 + m] = out.T.reshape(m, fleet.n, _STATE)
        check_finite(states[done + 1:done + 1 + m], done + 1, fleet.dt)
        done += m
        if progress is not None:
            progress(done, total)
    control, diag = _outputs_casadi(fleet, states)
    return states, control, diag
