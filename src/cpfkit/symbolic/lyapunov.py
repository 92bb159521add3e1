"""Lyapunov functions of Proposition 1: V (5), its claimed derivative (6), and V2."""

from __future__ import annotations

from typing import Any

from cpfkit.symbolic.backend import Ops
from cpfkit.symbolic.control_law import GainsLike
from cpfkit.symbolic.kinematics import ErrorState

__all__ = ["backstepping_lyapunov", "lyapunov", "lyapunov_rate_claimed", "lyapunov_rate_terms"]


def lyapunov(state: ErrorState, sigma: Any) -> Any:
    """``V = x_e**2/2 + y_e**2/2 + (psi_e - sigma)**2/2`` (eq. 5)."""
    return (state.x_e**2 + state.y_e**2 + (state.psi_e - sigma) ** 2) / 2


def lyapunov_rate_terms(state: ErrorState, sigma: Any, distance: Any, gains: GainsLike,
                        ops: Ops) -> tuple[Any, Any, Any]:
    """The three terms of eq. (6), each non-positive for admissible gains.

    ``-k3 x_e**2``, ``-k1 (psi_e - sigma)**2`` and ``-k2 |v| y_e**2 / (rho + eps0)``,
    where ``distance = rho(y_e)`` is the law's
    :meth:`~cpfkit.symbolic.control_law.PathFollowingLaw.approach_distance`
    (``|y_e|`` in the paper). The sign argument needs only ``rho >= 0``.
    """
    return (-gains.k3 * state.x_e**2, -gains.k1 * (state.psi_e - sigma) ** 2,
            -gains.k2 * ops.abs(state.v) * state.y_e**2 / (distance + gains.eps0))


def lyapunov_rate_claimed(state: ErrorState, sigma: Any, distance: Any, gains: GainsLike,
                          ops: Ops) -> Any:
    """Right-hand side of eq. (6): the sum of :func:`lyapunov_rate_terms`."""
    x_term, heading_term, path_term = lyapunov_rate_terms(state, sigma, distance, gains, ops)
    return x_term + heading_term + path_term


def backstepping_lyapunov(state: ErrorState, sigma: Any, phi: Any) -> Any:
    """``V2 = V + (r - phi)**2 / 2``, the backstepping extension of eq. (5)."""
    return lyapunov(state, sigma) + (state.r - phi) ** 2 / 2
