"""Serret-Frenet errors of an inertial pose with respect to a path frame.

``(x_e, y_e)`` are the coordinates of the robot in {T}: ``x_e`` along the
tangent, ``y_e`` to its left; ``psi_e = psi - psi_T(s)`` wrapped to (-pi, pi].
"""

from __future__ import annotations

from typing import Any

from cpfkit.symbolic.backend import Ops
from cpfkit.symbolic.path import arc_tangent_angle

__all__ = ["arc_frame_errors", "frame_errors", "frenet_errors", "heading_from_frame",
           "wrap_angle"]


def wrap_angle(angle: Any, ops: Ops) -> Any:
    """Wrap ``angle`` to (-pi, pi].

    ``angle - 2 pi ceil((angle - pi) / (2 pi))``: exact at +-pi (both map to
    +pi) and free of the sin/cos round trip of ``atan2(sin, cos)``.

    Examples
    --------
    >>> import math
    >>> from cpfkit.symbolic.backend import CASADI
    >>> float(wrap_angle(-math.pi, CASADI)) == math.pi
    True
    """
    two_pi = 2 * ops.pi
    return angle - two_pi * ops.ceil((angle - ops.pi) * (1 / two_pi))


def frame_errors(x: Any, y: Any, px: Any, py: Any, psi_T: Any, ops: Ops) -> tuple[Any, Any]:
    """Coordinates ``(x_e, y_e)`` of the point (x, y) in the frame at (px, py), angle psi_T."""
    dx, dy = x - px, y - py
    c, s = ops.cos(psi_T), ops.sin(psi_T)
    return (c * dx + s * dy, -s * dx + c * dy)


def arc_frame_errors(x: Any, y: Any, s: Any, x0: Any, y0: Any, h0: Any, kappa: Any, ops: Ops
                     ) -> tuple[Any, Any]:
    """``(x_e, y_e)`` of (x, y) in the frame at abscissa s of the arc ``(x0, y0, h0, kappa)``.

    The same as :func:`frame_errors` at ``p(s)`` of
    :func:`~cpfkit.symbolic.path.arc_position` (claim P1), in fewer sines: the
    chord ``p(s) - p0 = s sinc(theta) (cos, sin)(h0 + theta)``, ``theta = kappa s/2``,
    turned by ``-psi_T = -(h0 + 2 theta)`` is ``s sinc(theta) (cos theta, -sin theta)``.

    Examples
    --------
    Unit circle about the origin, counter-clockwise from (1, 0): at s = pi/2 the
    frame sits at (0, 1) with tangent (-1, 0), so (0.5, 2) is behind and right.

    >>> import math
    >>> from cpfkit.symbolic.backend import CASADI
    >>> [round(float(e), 12) for e in arc_frame_errors(0.5, 2, math.pi / 2, 1, 0, math.pi / 2,
    ...                                                  1, CASADI)]
    [-0.5, -1.0]
    """
    theta = kappa * s / 2
    chord = s * ops.sinc(theta)
    x_e, y_e = frame_errors(x, y, x0, y0, arc_tangent_angle(s, h0, kappa), ops)
    return x_e - ops.cos(theta) * chord, y_e + ops.sin(theta) * chord


def heading_from_frame(psi_T: Any, psi_e: Any, ops: Ops) -> tuple[Any, Any]:
    """``(cos psi, sin psi)`` of the heading ``psi = psi_T + psi_e`` (mod 2 pi).

    The rotation by psi_T composed with the rotation by psi_e. Wrapping
    psi_e shifts it by a multiple of 2 pi, which changes neither term, and the
    sines and cosines of psi_T and psi_e are those the frame errors and the
    law already use.

    Examples
    --------
    >>> import math
    >>> from cpfkit.symbolic.backend import CASADI
    >>> c, s = heading_from_frame(0.25, wrap_angle(7.0 - 0.25, CASADI), CASADI)
    >>> bool(abs(float(c) - math.cos(7.0)) < 1e-15 and abs(float(s) - math.sin(7.0)) < 1e-15)
    True
    """
    c_T, s_T, c_e, s_e = ops.cos(psi_T), ops.sin(psi_T), ops.cos(psi_e), ops.sin(psi_e)
    return (c_T * c_e - s_T * s_e, s_T * c_e + c_T * s_e)


def frenet_errors(x: Any, y: Any, psi: Any, s: Any, path: Any, ops: Ops) -> tuple[Any, Any, Any]:
    """Serret-Frenet errors ``(x_e, y_e, psi_e)`` of the pose (x, y, psi) at abscissa s.

    Parameters
    ----------
    x, y, psi : scalar or expression
        Inertial position [m] and heading [rad] of the robot.
    s : scalar or expression
        Abscissa [m] of the path frame {T}.
    path : Line or Circle
        The path.
    ops : Ops
        Symbolic engine.

    Returns
    -------
    x_e, y_e, psi_e
        Along-track error, cross-track error (left positive) and heading error
        wrapped to (-pi, pi].
    """
    px, py = path.position(s, ops)
    psi_T = path.tangent_angle(s, ops)
    x_e, y_e = frame_errors(x, y, px, py, psi_T, ops)
    return x_e, y_e, wrap_angle(psi - psi_T, ops)
