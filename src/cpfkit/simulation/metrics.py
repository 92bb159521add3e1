"""What a trajectory says about a design: settling time, actuator peaks and Lyapunov functions.

The functions take plain arrays, so that they serve any trajectory (a
simulation, a replayed run, a campaign): :class:`~cpfkit.simulation.simulate.SimulationResult`
calls them for its summary.

* :func:`settling_time` - the time after which every error stays below a
  tolerance (:data:`SETTLING_TOLERANCE` by default); a run has converged
  when that time leaves a hold of at least :data:`SETTLING_HOLD_FRACTION` of
  the horizon;
* :func:`peak_abs` - the largest magnitude of each column and when it occurs;
* :func:`lyapunov_series` - V of eq. (5) and the backstepping function
  V2 = V + (r - phi)^2 / 2 along the trajectory, from the same law and the
  same Lyapunov functions that the proofs use.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cpfkit._arrays import readonly
from cpfkit.symbolic.control_law import PathFollowingLaw
from cpfkit.symbolic.functions import GAIN_NAMES, evaluate, law_function
from cpfkit.symbolic.kinematics import ErrorState
from cpfkit.symbolic.lyapunov import backstepping_lyapunov, lyapunov

__all__ = ["SETTLING_HOLD_FRACTION", "SETTLING_TOLERANCE", "LyapunovSeries", "Peak",
           "error_signals", "has_converged", "held", "lyapunov_series", "peak_abs",
           "settling_hold", "settling_time"]

#: Default tolerance of :func:`settling_time`, in the units of each error (m, rad, m/s, xi).
SETTLING_TOLERANCE = 1e-3
#: A run has converged when it settled at least this fraction of its horizon before the end.
SETTLING_HOLD_FRACTION = 0.1
#: Relative slack of the hold comparison: t is k * dt in floating point, so a hold of exactly
#: the required length may come out a few ulps short.
HOLD_RTOL = 1e-12


def error_signals(diagnostics: np.ndarray, edges: Sequence[tuple[int, int]]) -> np.ndarray:
    """Every error that must vanish, shape (K+1, 4 n + m), from diagnostics (K+1, n, 5).

    Columns: x_e, y_e, psi_e and eta of each robot (robot 1 first within each
    kind), then ``xi_i - xi_j`` over each 1-based edge ``(i, j)``.

    Examples
    --------
    >>> d = np.zeros((1, 2, 5)); d[0, :, 3] = [1.0, 0.25]
    >>> error_signals(d, [(1, 2)]).tolist()
    [[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.75]]
    """
    diagnostics = np.asarray(diagnostics)
    count, n = diagnostics.shape[:2]
    own = diagnostics[:, :, [0, 1, 2, 4]].transpose(0, 2, 1).reshape(count, 4 * n)
    xi = diagnostics[:, :, 3]
    if not edges:
        return own
    i, j = (np.array(side) - 1 for side in zip(*edges, strict=True))
    return np.concatenate([own, xi[:, i] - xi[:, j]], axis=1)


def settling_time(t: np.ndarray, errors: np.ndarray,
                  tolerance: float = SETTLING_TOLERANCE) -> float | None:
    """The first sample time after which every error stays below ``tolerance`` in magnitude.

    Parameters
    ----------
    t : numpy.ndarray, shape (K+1,)
        Sample times.
    errors : numpy.ndarray, shape (K+1, m)
        One column per error signal.
    tolerance : float
        Bound on ``|error|`` (strict).

    Returns
    -------
    float or None
        ``t_k`` such that ``|errors[j]| < tolerance`` for every ``j >= k``;
        None when the last sample is not below the tolerance (not settled
        within the horizon). A sample that is not finite counts as above it.

    Examples
    --------
    >>> t = np.arange(5.0)
    >>> settling_time(t, np.array([[1.0], [1e-4], [2e-3], [1e-4], [0.0]]))
    3.0
    >>> settling_time(t, np.array([[0.0], [0.0], [0.0], [0.0], [1.0]])) is None
    True
    """
    above = ~np.all(np.abs(np.asarray(errors)) < tolerance, axis=1)
    if above.size == 0 or above[-1]:
        return None
    if not above.any():
        return float(t[0])
    return float(t[int(np.flatnonzero(above)[-1]) + 1])


def settling_hold(t: np.ndarray, hold_fraction: float = SETTLING_HOLD_FRACTION) -> float:
    """The hold [s] that convergence asks for: ``hold_fraction`` of the horizon of ``t``."""
    return hold_fraction * float(t[-1] - t[0])


def has_converged(t: np.ndarray, settled: float | None,
                  hold_fraction: float = SETTLING_HOLD_FRACTION) -> bool:
    """Whether a run that settled at ``settled`` then held for ``hold_fraction`` of its horizon.

    Examples
    --------
    >>> t = np.linspace(0.0, 100.0, 101)
    >>> has_converged(t, 85.0), has_converged(t, 95.0), has_converged(t, None)
    (True, False, False)
    """
    return held(float(t[-1]), settled, settling_hold(t, hold_fraction))


def held(end: float, settled: float | None, hold: float) -> bool:
    """Whether a run that settled at ``settled`` stayed settled ``hold`` seconds before ``end``.

    Examples
    --------
    >>> held(100.0, 80.0, 20.0), held(100.0, 80.5, 20.0), held(100.0, None, 20.0)
    (True, False, False)
    """
    if settled is None:
        return False
    return end - settled >= hold * (1 - HOLD_RTOL)


@dataclass(frozen=True)
class Peak:
    """The largest magnitude of one signal and the first time it is reached."""

    value: float
    time: float


def peak_abs(t: np.ndarray, values: np.ndarray) -> tuple[Peak, ...]:
    """``max |values[:, i]|`` for each column ``i``, with its time.

    Examples
    --------
    >>> peak_abs(np.array([0.0, 1.0, 2.0]), np.array([[1.0, 0.0], [-3.0, 0.5], [2.0, 0.1]]))
    (Peak(value=3.0, time=1.0), Peak(value=0.5, time=1.0))
    """
    magnitude = np.abs(np.asarray(values))
    at = np.argmax(magnitude, axis=0)
    return tuple(Peak(float(magnitude[k, i]), float(t[k])) for i, k in enumerate(at))


@dataclass(frozen=True)
class LyapunovSeries:
    """V (5) and V2 of each robot along a trajectory (read-only arrays, shape (K+1, n))."""

    V: np.ndarray
    V2: np.ndarray


def lyapunov_series(states: np.ndarray, controls: np.ndarray, diagnostics: np.ndarray,
                    curvature: np.ndarray, gains: dict[str, float],
                    law: PathFollowingLaw | None = None) -> LyapunovSeries:
    """Evaluate V of eq. (5) and V2 = V + (r - phi)^2 / 2 along a trajectory.

    sigma and phi come from :func:`~cpfkit.symbolic.functions.law_function`
    at the sampled errors, speed, yaw rate and force; V and V2 from
    :func:`~cpfkit.symbolic.lyapunov.lyapunov` and
    :func:`~cpfkit.symbolic.lyapunov.backstepping_lyapunov`, the functions
    that claims V1 and V2 differentiate.

    Parameters
    ----------
    states : numpy.ndarray, shape (K+1, n, 7)
        ``x, y, psi, v, r, s, tau``.
    controls : numpy.ndarray, shape (K+1, n, 3)
        ``F, N, s_dot``.
    diagnostics : numpy.ndarray, shape (K+1, n, 5)
        ``x_e, y_e, psi_e, xi, eta``.
    curvature : numpy.ndarray, shape (n,) or (K+1, n)
        ``c_c`` of each robot's path at each sample (constant on lines and circles).
    gains : dict
        ``k1, k2, k3, k4, eps0``.
    law : PathFollowingLaw, optional
        The law that drove the trajectory (default: the paper's); its sigma
        enters V and phi.

    Returns
    -------
    LyapunovSeries

    Notes
    -----
    With r = phi, (6) makes V non-increasing; with N from (3), V2 is
    non-increasing while sign(v) is constant. Where sign(v) changes, sigma
    jumps and so do V and V2.
    """
    x_e, y_e, psi_e = (diagnostics[..., k] for k in range(3))
    v, r, s = states[..., 3], states[..., 4], states[..., 5]
    function = law_function(PathFollowingLaw() if law is None else law)
    out = evaluate(function, x_e=x_e, y_e=y_e, psi_e=psi_e, v=v, r=r, s=s,
                   F=controls[..., 0], c_c=np.broadcast_to(curvature, v.shape),
                   **{g: gains[g] for g in GAIN_NAMES})
    state = ErrorState(x_e, y_e, psi_e, v, r, s)
    V = readonly(lyapunov(state, out["sigma"]), float, copy=False)
    V2 = readonly(backstepping_lyapunov(state, out["sigma"], out["phi"]), float, copy=False)
    return LyapunovSeries(V, V2)
