"""CasADi Functions of Proposition 1, built from the single definition of the law.

:func:`law_function` works in path-frame coordinates; :func:`controller_function`
adds the Serret-Frenet errors of an inertial pose, for lines and circles given
by their start point, start heading and curvature (see
:class:`~cpfkit.symbolic.path.Line` and :class:`~cpfkit.symbolic.path.Circle`).
Both have named inputs and outputs and take the gains as inputs, so one
Function serves every gain set.

The curvature is an input that is constant along the path (lines and
circles); ``d c_c / ds = 0`` therefore enters ``phi_dot``.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache
from types import SimpleNamespace

import casadi as ca
import numpy as np

from cpfkit.limits import LAW_CACHE_SIZE
from cpfkit.symbolic.backend import CASADI
from cpfkit.symbolic.control_law import PathFollowingLaw, is_cacheable
from cpfkit.symbolic.frenet import arc_frame_errors, wrap_angle
from cpfkit.symbolic.kinematics import ErrorState
from cpfkit.symbolic.path import arc_tangent_angle

__all__ = [
    "CONTROLLER_INPUTS",
    "CONTROLLER_OUTPUTS",
    "GAIN_NAMES",
    "LAW_INPUTS",
    "LAW_OUTPUTS",
    "controller_function",
    "evaluate",
    "law_function",
    "law_symbols",
]

GAIN_NAMES = ("k1", "k2", "k3", "k4", "eps0")
LAW_INPUTS = ("x_e", "y_e", "psi_e", "v", "r", "s", "F", "c_c", *GAIN_NAMES)
LAW_OUTPUTS = ("s_dot", "sigma", "delta", "phi", "phi_dot", "N")
CONTROLLER_INPUTS = ("x", "y", "psi", "v", "r", "s", "x0", "y0", "h0", "kappa", "F",
                     *GAIN_NAMES)
CONTROLLER_OUTPUTS = ("N", "s_dot", "x_e", "y_e", "psi_e", "sigma", "phi")

_DEFAULT_LAW = PathFollowingLaw()


def _symbols(names: Sequence[str]) -> dict[str, ca.SX]:
    return {name: ca.SX.sym(name) for name in names}


def law_function(law: PathFollowingLaw = _DEFAULT_LAW, name: str = "cpf_law") -> ca.Function:
    """Proposition 1 in path-frame coordinates as a CasADi Function.

    Parameters
    ----------
    law : PathFollowingLaw, optional
        The law (a subclass may alter one term).
    name : str, optional
        Name of the Function.

    Returns
    -------
    casadi.Function
        Inputs :data:`LAW_INPUTS`, outputs :data:`LAW_OUTPUTS` (all scalars).

    Examples
    --------
    >>> f = law_function()
    >>> out = f(x_e=0, y_e=0, psi_e=0, v=1, r=0, s=0, F=0, c_c=0,
    ...         k1=1, k2=0.5, k3=1, k4=1, eps0=1)
    >>> float(out["s_dot"]), float(out["N"])
    (1.0, 0.0)
    """
    if is_cacheable(law):
        return _cached_law_function(law, name)
    return _build_law_function(law, name)



@lru_cache(maxsize=LAW_CACHE_SIZE)
def _cached_law_function(law: PathFollowingLaw, name: str) -> ca.Function:
    return _build_law_function(law, name)


def law_symbols() -> tuple[ErrorState, dict[str, ca.SX], SimpleNamespace]:
    """SX symbols of :data:`LAW_INPUTS`, as an ErrorState, a dict by name and a gains namespace."""
    sym = _symbols(LAW_INPUTS)
    state = ErrorState(sym["x_e"], sym["y_e"], sym["psi_e"], sym["v"], sym["r"], sym["s"])
    return state, sym, SimpleNamespace(**{g: sym[g] for g in GAIN_NAMES})


def _build_law_function(law: PathFollowingLaw, name: str) -> ca.Function:
    state, sym, gains = law_symbols()
    terms = law.terms(state, sym["F"], lambda s: sym["c_c"], gains, CASADI)
    outputs = [getattr(terms, o) for o in LAW_OUTPUTS]
    return ca.Function(name, [sym[i] for i in LAW_INPUTS], outputs,
                       list(LAW_INPUTS), list(LAW_OUTPUTS))


def controller_function(law: PathFollowingLaw = _DEFAULT_LAW,
                        name: str = "cpf_controller") -> ca.Function:
    """Proposition 1 from an inertial pose, for a line or circle path.

    The path is given by ``(x0, y0, h0, kappa)``, see
    :meth:`~cpfkit.symbolic.path.Circle.arc`. The errors are those of
    :func:`~cpfkit.symbolic.frenet.frenet_errors`.

    Returns
    -------
    casadi.Function
        Inputs :data:`CONTROLLER_INPUTS`, outputs :data:`CONTROLLER_OUTPUTS`.
    """
    sym = _symbols(CONTROLLER_INPUTS)
    x_e, y_e = arc_frame_errors(sym["x"], sym["y"], sym["s"], sym["x0"], sym["y0"], sym["h0"],
                                sym["kappa"], CASADI)
    psi_T = arc_tangent_angle(sym["s"], sym["h0"], sym["kappa"])
    psi_e = wrap_angle(sym["psi"] - psi_T, CASADI)
    law_out = law_function(law)(
        x_e=x_e, y_e=y_e, psi_e=psi_e, v=sym["v"], r=sym["r"], s=sym["s"], F=sym["F"],
        c_c=sym["kappa"], **{g: sym[g] for g in GAIN_NAMES})
    values = {"x_e": x_e, "y_e": y_e, "psi_e": psi_e, **law_out}
    return ca.Function(name, [sym[i] for i in CONTROLLER_INPUTS],
                       [values[o] for o in CONTROLLER_OUTPUTS],
                       list(CONTROLLER_INPUTS), list(CONTROLLER_OUTPUTS))


def evaluate(function: ca.Function, **inputs: object) -> dict[str, np.ndarray]:
    """Evaluate a scalar-input ``function`` elementwise over broadcast numpy arrays.

    Parameters
    ----------
    function : casadi.Function
        A Function whose inputs and outputs are all scalars.
    **inputs : array_like
        One array (or scalar) per input name; they are broadcast together.

    Returns
    -------
    dict of str to numpy.ndarray
        One float64 array per output, with the broadcast shape.

    Examples
    --------
    >>> out = evaluate(law_function(), x_e=[0.0, 1.0], y_e=0, psi_e=0, v=1, r=0, s=0,
    ...                F=0, c_c=0, k1=1, k2=0.5, k3=1, k4=1, eps0=1)
    >>> out["s_dot"].tolist()
    [1.0, 2.0]
    """
    names = function.name_in()
    missing = set(names) - set(inputs)
    if missing:
        raise TypeError(f"evaluate: missing inputs {sorted(missing)}")
    arrays = np.broadcast_arrays(*(np.asarray(inputs[n], dtype=float) for n in names))
    shape = arrays[0].shape
    count = int(np.prod(shape)) if shape else 1
    mapped = function.map(count, "serial")
    result = mapped(*(a.reshape(1, count) for a in arrays))
    if not isinstance(result, (list, tuple)):
        result = [result]
    return {name: np.asarray(value, dtype=float).reshape(shape)
            for name, value in zip(function.name_out(), result, strict=True)}
