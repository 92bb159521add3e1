"""CasADi Functions of Proposition 1, built from the single definition of the law.

:func:`law_function` works in path-frame coordinates; :func:`controller_function`
adds the Serret-Frenet errors of an inertial pose, for lines and circles given
by their start point, start heading and curvature (see
:class:`~cpfkit.symbolic.path.Line` and :class:`~cpfkit.symbolic.path.Circle`).
Both have named inputs and outputs and take the gains as inputs, so one
Function serves every gain set.

In :func:`law_function` and :func:`controller_function` the curvature is an
input that is constant along the path (lines and circles), so ``d c_c / ds = 0``
enters ``phi_dot``; :func:`curve_law_function` takes ``dc_c/ds`` as well, for
general paths (:mod:`cpfkit.symbolic.curve`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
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
    "CURVE_LAW_INPUTS",
    "GAIN_NAMES",
    "LAW_INPUTS",
    "LAW_OUTPUTS",
    "controller_function",
    "curve_law_function",
    "evaluate",
    "law_function",
    "law_symbols",
]

GAIN_NAMES = ("k1", "k2", "k3", "k4", "eps0")
LAW_INPUTS = ("x_e", "y_e", "psi_e", "v", "r", "s", "F", "c_c", *GAIN_NAMES)
#: Inputs of :func:`curve_law_function`: :data:`LAW_INPUTS` and ``dc_ds``.
CURVE_LAW_INPUTS = (*LAW_INPUTS, "dc_ds")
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
    return _law(law, name, varying=False)


def curve_law_function(law: PathFollowingLaw = _DEFAULT_LAW,
                       name: str = "cpf_curve_law") -> ca.Function:
    """Proposition 1 in path-frame coordinates on a path of varying curvature.

    As :func:`law_function`, with one more input ``dc_ds``: the curvature ``c_c``
    at the frame is a variable of the closed loop whose time rate is
    ``(dc_c/ds) s_dot``, so that phi_dot (and N) contain the ``dc_c/ds`` term of
    a general path. With ``dc_ds = 0`` it is :func:`law_function`.

    Returns
    -------
    casadi.Function
        Inputs :data:`CURVE_LAW_INPUTS`, outputs :data:`LAW_OUTPUTS`.
    """
    return _law(law, name, varying=True)


def _law(law: PathFollowingLaw, name: str, varying: bool) -> ca.Function:
    if is_cacheable(law):
        return _cached_law_function(law, name, varying)
    return _build_law_function(law, name, varying)


@lru_cache(maxsize=LAW_CACHE_SIZE)
def _cached_law_function(law: PathFollowingLaw, name: str, varying: bool) -> ca.Function:
    return _build_law_function(law, name, varying)


def law_symbols() -> tuple[ErrorState, dict[str, ca.SX], SimpleNamespace]:
    """SX symbols of :data:`LAW_INPUTS`, as an ErrorState, a dict by name and a gains namespace."""
    sym = _symbols(LAW_INPUTS)
    state = ErrorState(sym["x_e"], sym["y_e"], sym["psi_e"], sym["v"], sym["r"], sym["s"])
    return state, sym, SimpleNamespace(**{g: sym[g] for g in GAIN_NAMES})


def _build_law_function(law: PathFollowingLaw, name: str, varying: bool) -> ca.Function:
    """The law with a constant curvature input, or (``varying``) one moving at dc_ds s_dot."""
    state, sym, gains = law_symbols()
    inputs, names = [sym[i] for i in LAW_INPUTS], list(LAW_INPUTS)
    moving: list[tuple[ca.SX, Callable[[ca.SX], ca.SX]]] = []
    if varying:
        dc_ds = ca.SX.sym("dc_ds")
        inputs, names = [*inputs, dc_ds], list(CURVE_LAW_INPUTS)
        moving = [(sym["c_c"], lambda s_dot: dc_ds * s_dot)]
    terms = law.terms(state, sym["F"], lambda s: sym["c_c"], gains, CASADI,
                      path_variables=moving)
    return ca.Function(name, inputs, [getattr(terms, o) for o in LAW_OUTPUTS], names,
                       list(LAW_OUTPUTS))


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
