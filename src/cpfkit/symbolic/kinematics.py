"""Robot kinematics in the path frame (eq. 1) and rigid-body dynamics (eq. 2)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from cpfkit.symbolic.backend import Ops

__all__ = ["ErrorState", "dynamics", "error_kinematics", "unicycle"]


@dataclass(frozen=True)
class ErrorState:
    """State of one robot in path-frame coordinates.

    Attributes
    ----------
    x_e, y_e : scalar or expression
        Coordinates [m] of the robot in the path frame {T}.
    psi_e : scalar or expression
        Heading error ``psi - psi_T(s)`` [rad].
    v, r : scalar or expression
        Speed [m/s] and yaw rate [rad/s].
    s : scalar or expression
        Abscissa [m] of the frame origin along the path.
    """

    x_e: Any
    y_e: Any
    psi_e: Any
    v: Any
    r: Any
    s: Any

    def as_tuple(self) -> tuple[Any, ...]:
        """Return ``(x_e, y_e, psi_e, v, r, s)``."""
        return (self.x_e, self.y_e, self.psi_e, self.v, self.r, self.s)


def error_kinematics(state: ErrorState, s_dot: Any, c_c: Any, ops: Ops) -> tuple[Any, Any, Any]:
    """Rates ``(x_e_dot, y_e_dot, psi_e_dot)`` of the path-frame errors (eq. 1).

    Parameters
    ----------
    state : ErrorState
        Current errors, speed and yaw rate.
    s_dot : scalar or expression
        Rate of the abscissa of {T} (a free input here; eq. 4 chooses it).
    c_c : scalar or expression
        Path curvature at s.
    ops : Ops
        Symbolic engine.

    Notes
    -----
    Eq. (1): ``x_e' = (y_e c_c - 1) s' + v cos psi_e``,
    ``y_e' = -x_e c_c s' + v sin psi_e``, ``psi_e' = r - c_c s'``.
    Claim K1 derives it from :func:`unicycle` and the moving frame.
    """
    return ((state.y_e * c_c - 1) * s_dot + state.v * ops.cos(state.psi_e),
            -state.x_e * c_c * s_dot + state.v * ops.sin(state.psi_e),
            state.r - c_c * s_dot)


def unicycle(v: Any, psi: Any, r: Any, ops: Ops,
             heading: tuple[Any, Any] | None = None) -> tuple[Any, Any, Any]:
    """Inertial unicycle rates ``(x_dot, y_dot, psi_dot) = (v cos psi, v sin psi, r)``.

    ``heading``, if given, is ``(cos psi, sin psi)`` already at hand (for
    instance from :func:`~cpfkit.symbolic.frenet.heading_from_frame`); it saves
    evaluating them again.
    """
    cos_psi, sin_psi = heading if heading is not None else (ops.cos(psi), ops.sin(psi))
    return (v * cos_psi, v * sin_psi, r)


def dynamics(F: Any, N: Any) -> tuple[Any, Any]:
    """Rates ``(v_dot, r_dot) = (F/m, N/I)`` with m = I = 1 (eq. 2)."""
    return (F, N)
