"""Numeric description of a fleet, as the generated C and the simulators consume it.

:class:`FleetData` is what the C package needs to know about a scenario:
paths, initial states, gains, leader and neighbour lists, all plain numbers,
and the path-following law (which sigma) that the controller is built from.
:meth:`cpfkit.simulation.scenario.Scenario.fleet_data` builds it from a
scenario file; it is defined beside the robot model it feeds, so that neither
code generation nor the CasADi simulator depends on the other.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any

import casadi as ca
import numpy as np

from cpfkit._arrays import readonly
from cpfkit.errors import ScenarioError
from cpfkit.symbolic.backend import CASADI
from cpfkit.symbolic.control_law import PathFollowingLaw, law_options
from cpfkit.symbolic.coordination_law import CoordinationLaw
from cpfkit.symbolic.functions import GAIN_NAMES
from cpfkit.symbolic.path_family import ARC, CurveFamily, PathFamily
from cpfkit.symbolic.robot import LEADER_NAMES, ROBOT_GAIN_NAMES, STATE_NAMES, robot_functions

__all__ = ["FleetData", "casadi_fleet_rate"]


def _finite(name: str, value: Any, shape: tuple[int, ...]) -> np.ndarray:
    """A read-only float copy of ``value``; ScenarioError unless it has ``shape`` and is finite."""
    return readonly(value, float, shape=shape, finite=True, name=name, error=ScenarioError)


@dataclass(frozen=True)
class FleetData:
    """Paths, initial states, gains, leader and graph of n robots.

    Parameters
    ----------
    paths : array_like, shape (n, 5)
        Each robot's ``path`` input in ``family``'s names: ``(x0, y0, h0, kappa, R)``
        for lines and circles (:func:`~cpfkit.symbolic.robot.path_vector`),
        ``(curve, ox, oy, scale, R)`` for copies of curves.
    initial : array_like, shape (n, 7)
        Rows ``(x, y, psi, v, r, s, tau)`` at t = 0.
    gains : array_like, shape (7,)
        ``(k1, k2, k3, k4, eps0, a, b)``.
    leader : array_like, shape (2,)
        ``(v_L, v_L_dot)``.
    neighbours : sequence of sequences of int
        ``neighbours[i]`` lists the 0-based j in J_i (robot i receives xi_j).
    dt : float
        Step [s], > 0.
    steps : int
        Number of steps, >= 0.
    law : PathFollowingLaw, default PathFollowingLaw()
        The law of Proposition 1 (the paper's sigma, or
        :class:`~cpfkit.symbolic.control_law.SmoothSigmaLaw`), checked against
        the gains with its ``check_gains``.
    family : ArcFamily or CurveFamily, default ARC
        What the rows of ``paths`` mean (:mod:`cpfkit.symbolic.path_family`).

    Examples
    --------
    >>> f = FleetData(paths=[[2, 0, 1.57, 0.5, 2]], initial=[[0, 0, 0, 0.2, 0, 0, 0]],
    ...               gains=[1, 0.8, 1, 2, 0.5, 2, 1], leader=[0.1, 0], neighbours=[[]],
    ...               dt=0.01, steps=10)
    >>> f.n, f.csr()[0].tolist()
    (1, [0, 0])
    """

    paths: Any
    initial: Any
    gains: Any
    leader: Any
    neighbours: Any
    dt: float
    steps: int
    law: PathFollowingLaw = field(default_factory=PathFollowingLaw)
    family: PathFamily = ARC

    def __post_init__(self) -> None:
        n = len(self.neighbours)
        object.__setattr__(self, "paths", _finite("fleet.paths", self.paths,
                                                  (n, len(self.family.names))))
        if isinstance(self.family, CurveFamily):
            _check_copies(self.paths, len(self.family.templates))
        object.__setattr__(self, "initial", _finite("fleet.initial", self.initial,
                                                    (n, len(STATE_NAMES))))
        object.__setattr__(self, "gains", _finite("fleet.gains", self.gains,
                                                  (len(ROBOT_GAIN_NAMES),)))
        object.__setattr__(self, "leader", _finite("fleet.leader", self.leader,
                                                   (len(LEADER_NAMES),)))
        lists = []
        for i, row in enumerate(self.neighbours):
            items = tuple(row)
            for j in items:
                if isinstance(j, bool) or not isinstance(j, (int, np.integer)) \
                        or not 0 <= j < n or j == i:
                    raise ScenarioError(
                        f"fleet.neighbours[{i}] must hold indices in 0..{n - 1} other than "
                        f"{i}, got {list(items)}")
            lists.append(tuple(int(j) for j in items))
        object.__setattr__(self, "neighbours", tuple(lists))
        if not (isinstance(self.dt, (int, float)) and math.isfinite(self.dt) and self.dt > 0):
            raise ScenarioError(f"fleet.dt must be finite and > 0, got {self.dt!r}")
        if isinstance(self.steps, bool) or not isinstance(self.steps, (int, np.integer)) \
                or self.steps < 0:
            raise ScenarioError(f"fleet.steps must be an integer >= 0, got {self.steps!r}")
        object.__setattr__(self, "dt", float(self.dt))
        object.__setattr__(self, "steps", int(self.steps))
        if not isinstance(self.law, PathFollowingLaw):
            raise ScenarioError(f"fleet.law must be a PathFollowingLaw, got {self.law!r}")
        proposition1 = self.gains[:len(GAIN_NAMES)].tolist()  # k1..eps0, without a and b
        self.law.check_gains(SimpleNamespace(**dict(zip(GAIN_NAMES, proposition1, strict=True))))

    @property
    def n(self) -> int:
        """Number of robots."""
        return len(self.neighbours)

    def csr(self) -> tuple[np.ndarray, np.ndarray]:
        """Neighbour lists as compressed sparse rows ``(start[n+1], index)`` of int32."""
        start = np.zeros(self.n + 1, dtype=np.int32)
        start[1:] = np.cumsum([len(row) for row in self.neighbours])
        index = np.array([j for row in self.neighbours for j in row], dtype=np.int32)
        return start, index

    def as_dict(self) -> dict[str, Any]:
        """Plain-Python form (lists and floats), e.g. for hashing."""
        return {"paths": self.paths.tolist(), "initial": self.initial.tolist(),
                "gains": self.gains.tolist(), "leader": self.leader.tolist(),
                "neighbours": [list(r) for r in self.neighbours], "dt": self.dt,
                "steps": self.steps, "law": law_options(self.law),
                "family": self.family.describe()}


def _check_copies(paths: np.ndarray, templates: int) -> None:
    """Rows ``(curve, ox, oy, scale, R)``: a template index, scale > 0 and R > 0."""
    for i, (curve, _, _, scale, radius) in enumerate(paths):
        if not (curve == int(curve) and 0 <= curve < templates):
            raise ScenarioError(f"fleet.paths[{i}] curve must be a template index in "
                                f"0..{templates - 1}, got {curve!r}")
        if not (scale > 0 and radius > 0):
            raise ScenarioError(f"fleet.paths[{i}] must have scale > 0 and R > 0, got "
                                f"scale {scale!r}, R {radius!r}")


def casadi_fleet_rate(fleet: FleetData) -> ca.Function:
    """Time derivative of the coupled fleet as a CasADi Function ``X[7 x n] -> X_dot``.

    Column i of ``X`` is the state of robot i; ``(L xi)_i`` (16) is formed from the
    xi of all robots at the same ``X`` by :meth:`CoordinationLaw.laplacian_row`; the
    controller is that of ``fleet.law``. The simulator integrates this Function, and
    claim C6 linearises it.
    """
    funcs = robot_functions(fleet.law, family=fleet.family)
    n = fleet.n
    paths = ca.DM(fleet.paths.T)
    X = ca.MX.sym("X", len(STATE_NAMES), n)
    xi = funcs["xi"].map(n)(X, paths)
    law = CoordinationLaw()
    lxi = ca.horzcat(*(law.laplacian_row(xi[i], [xi[j] for j in fleet.neighbours[i]], CASADI)
                       for i in range(n)))
    rate = funcs["rhs"].map(n)(X, paths, ca.DM(fleet.gains), ca.DM(fleet.leader), lxi)
    return ca.Function("cpf_fleet_rate", [X], [rate], ["X"], ["rate"])
