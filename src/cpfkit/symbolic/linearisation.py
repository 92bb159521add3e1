"""The path-following loop linearised about the path: Proposition 1, locally.

The closed loop of one robot in path-frame coordinates, ``z = (x_e, y_e, psi_e, r)``,
moves by (1) with the virtual target's rate (4) and by ``r_dot = N`` of (3). With
the speed held (``F = 0``, v constant and != 0) and a constant curvature c_c, the
path ``x_e = y_e = psi_e = 0``, ``r = phi`` is an equilibrium (there ``phi = c_c v``).
:func:`linearisation_function` is the Jacobian of that loop at the path, taken by
CasADi from the same law Functions that the controller and its C code are built
from (:func:`~cpfkit.symbolic.functions.law_function`); nothing is typed here.
Claim L1 reads it back into sympy, gives its characteristic polynomial and proves
it Hurwitz by Routh-Hurwitz.

Its slowest eigenvalue is the local exponential rate of path following,
:func:`local_rate`, and claim L1 also checks the floor
``min(k1, k3, k4, k2 |v| / eps0)`` (:func:`rate_floor`) that the structure of the
backstepping design predicts.
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import lru_cache

import casadi as ca
import numpy as np

from cpfkit.limits import LAW_CACHE_SIZE
from cpfkit.symbolic.backend import CASADI
from cpfkit.symbolic.control_law import PathFollowingLaw, is_cacheable
from cpfkit.symbolic.functions import GAIN_NAMES, law_function
from cpfkit.symbolic.kinematics import ErrorState, error_kinematics

__all__ = ["LINEAR_PARAMETERS", "LINEAR_STATE", "linearisation_function", "local_eigenvalues",
           "local_rate",
           "rate_floor"]

#: The state of the linearised loop, in this order.
LINEAR_STATE = ("x_e", "y_e", "psi_e", "r")
#: The inputs of :func:`linearisation_function`: the speed, the curvature and the gains.
LINEAR_PARAMETERS = ("v", "c_c", *GAIN_NAMES)


def linearisation_function(law: PathFollowingLaw | None = None) -> ca.Function:
    """CasADi Function ``(v, c_c, k1..k4, eps0) -> J``: the 4 x 4 Jacobian of the loop at the path.

    ``J[i, j] = d z_dot_i / d z_j`` with ``z =`` :data:`LINEAR_STATE`, at
    ``x_e = y_e = psi_e = 0``, ``r = phi``, ``F = 0``.

    Examples
    --------
    >>> J = linearisation_function()(v=1, c_c=0, k1=1, k2=0.8, k3=1, k4=2, eps0=0.5)["J"]
    >>> np.asarray(J)[0].tolist()  # x_e_dot = -k3 x_e + c_c v y_e
    [-1.0, 0.0, 0.0, 0.0]
    """
    law = PathFollowingLaw() if law is None else law
    if is_cacheable(law):
        return _cached(law)
    return _build(law)


@lru_cache(maxsize=LAW_CACHE_SIZE)
def _cached(law: PathFollowingLaw) -> ca.Function:
    return _build(law)


def _build(law: PathFollowingLaw) -> ca.Function:
    names = ("x_e", "y_e", "psi_e", "v", "r", "s", "F", "c_c", *GAIN_NAMES)
    sym = {n: ca.SX.sym(n) for n in names}
    out = law_function(law)(**sym)
    state = ErrorState(sym["x_e"], sym["y_e"], sym["psi_e"], sym["v"], sym["r"], sym["s"])
    rates = ca.vertcat(*error_kinematics(state, out["s_dot"], sym["c_c"], CASADI), out["N"])
    z = ca.vertcat(*(sym[n] for n in LINEAR_STATE))
    jac = ca.jacobian(rates, z)
    on_path = ca.vertcat(sym["x_e"], sym["y_e"], sym["psi_e"], sym["F"])
    phi = ca.substitute(out["phi"], on_path, ca.DM.zeros(4))
    jac = ca.substitute(ca.substitute(jac, on_path, ca.DM.zeros(4)), sym["r"], phi)
    params = [sym[n] for n in LINEAR_PARAMETERS]
    return ca.Function("cpf_linearisation", params, [jac], list(LINEAR_PARAMETERS), ["J"])


def local_eigenvalues(v: float, c_c: float, gains: Mapping[str, float],
                      law: PathFollowingLaw | None = None) -> np.ndarray:
    """The eigenvalues of the linearised loop at speed ``v`` and curvature ``c_c``."""
    J = linearisation_function(law)(v=v, c_c=c_c, **{g: gains[g] for g in GAIN_NAMES})["J"]
    return np.linalg.eigvals(np.asarray(J, dtype=float))


def local_rate(v: float, c_c: float, gains: Mapping[str, float],
               law: PathFollowingLaw | None = None) -> float:
    """``-max Re(lambda)`` of the linearised loop: its local exponential rate [1/s].

    Examples
    --------
    >>> round(local_rate(0.2, 0.5, {"k1": 1, "k2": 0.8, "k3": 1, "k4": 2, "eps0": 0.5}), 6)
    0.367956
    """
    return float(-np.max(local_eigenvalues(v, c_c, gains, law).real))


def rate_floor(v: float, gains: Mapping[str, float]) -> float:
    """``min(k1, k3, k4, k2 |v| / eps0)``: the least local rate, whatever the curvature.

    In the coordinates ``(x_e, y_e, psi_e - sigma, r - phi)`` the linearised loop is
    ``D + S`` with ``D = -diag(k3, k2 |v|/eps0, k1, k4)`` and S skew-symmetric, so
    every eigenvalue has ``Re <= max D`` (claim L1 checks this bound by sampling).
    """
    return float(min(gains["k1"], gains["k3"], gains["k4"],
                     gains["k2"] * abs(v) / gains["eps0"]))
