"""CasADi Functions of one robot: the controller, the closed-loop RHS and one RK4 step.

They are built by calling :func:`~cpfkit.symbolic.functions.controller_function`
(Proposition 1) on SX symbols, after the force F of the coordination law
(:class:`~cpfkit.symbolic.coordination_law.CoordinationLaw`, eqs. 8, 9, 18),
because ``phi_dot`` depends on F. No equation of the paper is typed here.

Every Function has the same vector inputs, in this order:

========  =====  ==========================================================
name      size   entries
========  =====  ==========================================================
state     7      :data:`STATE_NAMES` ``x, y, psi, v, r, s, tau``
path      5      the family's names (:mod:`cpfkit.symbolic.path_family`): lines and
                 circles ``x0, y0, h0, kappa, R``; curves ``curve, ox, oy, scale, R``
                 (``R = ds/dxi`` in both)
gains     7      :data:`ROBOT_GAIN_NAMES` ``k1, k2, k3, k4, eps0, a, b``
leader    2      :data:`LEADER_NAMES` ``v_L, v_L_dot``
lxi       1      ``(L xi)_i = sum_{j in J_i} (xi_i - xi_j)``
========  =====  ==========================================================

``s`` is the arc length of the virtual target and ``tau`` its curve parameter,
which moves at ``s_dot / |q'(tau)|`` (on lines and circles ``tau = s``).

The fleet couples robots only through ``lxi``; a fleet step is a loop over
robots (see the C driver ``cpf.c``), never one flattened expression.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache
from typing import Any

import casadi as ca

from cpfkit.limits import LAW_CACHE_SIZE
from cpfkit.symbolic.backend import CASADI
from cpfkit.symbolic.control_law import PathFollowingLaw, is_cacheable
from cpfkit.symbolic.coordination_law import CoordinationLaw
from cpfkit.symbolic.frenet import heading_from_frame
from cpfkit.symbolic.functions import GAIN_NAMES
from cpfkit.symbolic.kinematics import ErrorState, dynamics, unicycle
from cpfkit.symbolic.lyapunov import backstepping_lyapunov, lyapunov
from cpfkit.symbolic.path import Circle, Line
from cpfkit.symbolic.path_family import ARC, ARC_PATH_NAMES, PathFamily

__all__ = [
    "CONTROL_NAMES",
    "DIAGNOSTIC_NAMES",
    "INPUT_NAMES",
    "LEADER_NAMES",
    "LYAPUNOV_NAMES",
    "PATH_NAMES",
    "ROBOT_GAIN_NAMES",
    "STATE_NAMES",
    "path_vector",
    "rk4_step",
    "robot_functions",
]

STATE_NAMES = ("x", "y", "psi", "v", "r", "s", "tau")
#: The ``path`` input of lines and circles (:data:`~cpfkit.symbolic.path_family.ARC`).
PATH_NAMES = ARC_PATH_NAMES
#: The ``gains`` input: Proposition 1's gains (:data:`~cpfkit.symbolic.functions.GAIN_NAMES`),
#: then the coordination gains a, b of (16)-(18).
ROBOT_GAIN_NAMES = (*GAIN_NAMES, "a", "b")
LEADER_NAMES = ("v_L", "v_L_dot")
CONTROL_NAMES = ("F", "N", "s_dot")
DIAGNOSTIC_NAMES = ("x_e", "y_e", "psi_e", "xi", "eta")
#: Outputs of the ``lyapunov`` Function: V of eq. (5) and V2 = V + (r - phi)^2 / 2.
LYAPUNOV_NAMES = ("V", "V2")
INPUT_NAMES = ("state", "path", "gains", "leader", "lxi")

_LAW = CoordinationLaw()
_DEFAULT_PATH_LAW = PathFollowingLaw()


def path_vector(path: Line | Circle) -> tuple[float, float, float, float, float]:
    """Return the ``path`` input ``(x0, y0, h0, kappa, R)`` of a line or circle."""
    return (*path.arc(), path.radius)


def rk4_step(rate: Callable[[Any], Any], y: Any, h: Any) -> Any:
    """One classical Runge-Kutta step ``y(t) -> y(t + h)`` of ``y' = rate(y)``.

    Works on anything with ``+`` and scalar ``*`` (CasADi, numpy).

    Examples
    --------
    >>> round(float(rk4_step(lambda y: y, 1.0, 0.1)), 12)  # exp(0.1) to O(h^5)
    1.105170833333
    """
    k1 = rate(y)
    k2 = rate(y + h / 2 * k1)
    k3 = rate(y + h / 2 * k2)
    k4 = rate(y + h * k3)
    return y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def _inputs(family: PathFamily) -> dict[str, ca.SX]:
    sizes = (len(STATE_NAMES), len(family.names), len(ROBOT_GAIN_NAMES), len(LEADER_NAMES), 1)
    return {name: ca.SX.sym(name, size) for name, size in zip(INPUT_NAMES, sizes, strict=True)}


def _closed_loop(law: PathFollowingLaw, family: PathFamily, state: Any, path: Any, gains: Any,
                 leader: Any, lxi: Any) -> tuple[dict[str, Any], Any]:
    """Controller outputs and state rate of one robot under ``law``, as SX expressions."""
    st = dict(zip(STATE_NAMES, ca.vertsplit(state), strict=True))
    pa = dict(zip(family.names, ca.vertsplit(path), strict=True))
    ga = dict(zip(ROBOT_GAIN_NAMES, ca.vertsplit(gains), strict=True))
    v_L, v_L_dot = ca.vertsplit(leader)
    coord = _LAW.terms(st["s"], st["v"], pa["R"], lxi, v_L, v_L_dot, ga["a"], ga["b"], CASADI)
    pf = family.controller(law, st, pa, coord.F, ga)
    errors = ErrorState(pf["x_e"], pf["y_e"], pf["psi_e"], st["v"], st["r"], st["s"])
    values = {"F": coord.F, "N": pf["N"], "s_dot": pf["s_dot"], "x_e": pf["x_e"],
              "y_e": pf["y_e"], "psi_e": pf["psi_e"], "xi": coord.xi, "eta": coord.eta,
              "V": lyapunov(errors, pf["sigma"]),
              "V2": backstepping_lyapunov(errors, pf["sigma"], pf["phi"])}
    # cos psi and sin psi from the frame the controller already rotated into (no new sine)
    heading = heading_from_frame(pf["psi_T"], pf["psi_e"], CASADI)
    x_dot, y_dot, psi_dot = unicycle(st["v"], st["psi"], st["r"], CASADI, heading)
    v_dot, r_dot = dynamics(coord.F, pf["N"])
    # The curve parameter moves at s_dot / |q'(tau)| (|q'| = 1 on lines and circles).
    rate = ca.vertcat(x_dot, y_dot, psi_dot, v_dot, r_dot, pf["s_dot"],
                      pf["s_dot"] / pf["speed"])
    return values, rate


def robot_functions(law: PathFollowingLaw | None = None, *, family: PathFamily = ARC,
                    prefix: str = "cpf_gen_") -> dict[str, ca.Function]:
    """The five per-robot CasADi Functions that are exported as C.

    Parameters
    ----------
    law : PathFollowingLaw, optional
        The path-following law (default: the paper's, ``PathFollowingLaw()``;
        :class:`~cpfkit.symbolic.control_law.SmoothSigmaLaw` for the smooth
        sigma). Laws compare by value, so equal laws share one cached set.
    family : ArcFamily or CurveFamily, optional
        What the ``path`` input means (default: lines and circles,
        :data:`~cpfkit.symbolic.path_family.ARC`); a
        :class:`~cpfkit.symbolic.path_family.CurveFamily` bakes its templates in.
    prefix : str, optional
        Prefix of the Function names (and so of the C symbols).

    Returns
    -------
    dict of str to casadi.Function
        ``"controller"``: inputs :data:`INPUT_NAMES`, outputs ``control``
        (:data:`CONTROL_NAMES`) and ``diagnostics`` (:data:`DIAGNOSTIC_NAMES`).
        ``"rhs"``: outputs ``rate``, the time derivative of ``state``.
        ``"rk4"``: inputs :data:`INPUT_NAMES` and ``h``, output ``next``, one
        RK4 step with ``lxi`` held over the step (a robot on its own, between
        two messages; the fleet integrator does not use it).
        ``"xi"``: inputs ``state``, ``path``, output ``xi`` (what a robot sends).
        ``"lyapunov"``: inputs :data:`INPUT_NAMES`, output ``lyapunov``
        (:data:`LYAPUNOV_NAMES`): V of eq. (5) and the backstepping function V2
        at the robot's state, from the same sigma and phi as the controller
        (for monitoring a run: V2 is non-increasing while sign(v) is constant).

    Examples
    --------
    >>> f = robot_functions()["controller"]
    >>> out = f(state=[0, 0, 0, 1, 0, 0, 0], path=[0, 0, 0, 0, 1],
    ...         gains=[1, 0.8, 1, 2, 0.5, 2, 1], leader=[1, 0], lxi=0)
    >>> [float(c) for c in out["control"].nonzeros()]  # on the path at the leader speed
    [0.0, 0.0, 1.0]
    """
    law = _DEFAULT_PATH_LAW if law is None else law
    if not isinstance(law, PathFollowingLaw):
        raise TypeError(f"law must be a PathFollowingLaw, got {law!r}")
    if is_cacheable(law):
        return _cached_robot_functions(law, family, prefix)
    return _build_robot_functions(law, family, prefix)


@lru_cache(maxsize=LAW_CACHE_SIZE)
def _cached_robot_functions(law: PathFollowingLaw, family: PathFamily, prefix: str
                            ) -> dict[str, ca.Function]:
    return _build_robot_functions(law, family, prefix)


def _build_robot_functions(law: PathFollowingLaw, family: PathFamily, prefix: str
                           ) -> dict[str, ca.Function]:
    sym = _inputs(family)
    args = [sym[n] for n in INPUT_NAMES]
    values, rate = _closed_loop(law, family, *args)
    opts = {"cse": True}
    controller = ca.Function(
        f"{prefix}controller", args,
        [ca.vertcat(*(values[n] for n in CONTROL_NAMES)),
         ca.vertcat(*(values[n] for n in DIAGNOSTIC_NAMES))],
        list(INPUT_NAMES), ["control", "diagnostics"], opts)
    rhs = ca.Function(f"{prefix}rhs", args, [rate], list(INPUT_NAMES), ["rate"], opts)
    h = ca.SX.sym("h")
    nxt = rk4_step(lambda y: rhs(y, *args[1:]), sym["state"], h)
    rk4 = ca.Function(f"{prefix}rk4", [*args, h], [nxt], [*INPUT_NAMES, "h"], ["next"], opts)
    xi = ca.Function(f"{prefix}xi", [sym["state"], sym["path"]], [values["xi"]],
                     ["state", "path"], ["xi"], opts)
    lyap = ca.Function(f"{prefix}lyapunov", args,
                       [ca.vertcat(*(values[n] for n in LYAPUNOV_NAMES))], list(INPUT_NAMES),
                       ["lyapunov"], opts)
    return {"controller": controller, "rhs": rhs, "rk4": rk4, "xi": xi, "lyapunov": lyap}
