"""The coordination law of Proposition 2: xi, eta (8), u (18) and F (9) for one vehicle,
and the fleet's inputs in matrix form (16) and decentralized form (18).

Each term is one method of :class:`CoordinationLaw`. They use only ``+ - * /``,
so the same definition yields exact sympy expressions and CasADi SX graphs;
the ``ops`` argument is kept for symmetry with
:class:`~cpfkit.symbolic.control_law.PathFollowingLaw` (and for subclasses that
need elementary functions, e.g. a deliberately wrong mutant).

Conventions (``CONVENTIONS.md``): an edge ``[i, j]`` means vehicle i receives
``xi_j`` (j is in J_i), and ``(L xi)_i = sum_{j in J_i} (xi_i - xi_j)``. The
leader speed ``v_L`` is the rate of ``xi``; ``R = ds/dxi`` is constant (the
paper's Note before Proposition 2: lines and nested circles).

:func:`coordination_input_matrix` and :func:`coordination_input_decentralized`
are written for sympy, so claim C1 can prove them equal for symbolic gains,
radii, speeds, path parameters and edge weights. The decentralized form is
assembled from the per-vehicle :class:`CoordinationLaw` (the one simulated and
compiled to C); the matrix form is eq. (16) as printed.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import sympy as sp

from cpfkit.symbolic.backend import SYMPY, Ops

__all__ = [
    "CoordinationLaw",
    "CoordinationTerms",
    "coordination_input_decentralized",
    "coordination_input_matrix",
]


@dataclass(frozen=True)
class CoordinationTerms:
    """The terms of Proposition 2 for one vehicle.

    Attributes
    ----------
    xi : expression
        Path parameter ``s / R`` (Section III).
    eta : expression
        Speed-tracking error, eq. (8).
    u : expression
        Coordination input ``eta_dot``, eq. (18).
    F : expression
        Force ``v_dot``, eq. (9) solved for F.
    """

    xi: Any
    eta: Any
    u: Any
    F: Any


class CoordinationLaw:
    """Proposition 2 of the paper for one vehicle, one method per equation.

    Examples
    --------
    >>> import sympy as sp
    >>> from cpfkit.symbolic.backend import SYMPY
    >>> v, R, vL, lxi, a, b = sp.symbols("v R v_L lxi a b")
    >>> law = CoordinationLaw()
    >>> law.coordination_input(law.speed_error(v, R, vL, SYMPY), R, lxi, a, b, SYMPY)
    -R*b*lxi - a*(-R*v_L + v)
    >>> law.laplacian_row(sp.Symbol("xi1"), [sp.Symbol("xi2")], SYMPY)
    xi1 - xi2
    """

    def path_parameter(self, s: Any, R: Any, ops: Ops) -> Any:
        """``xi = s / R``: arc length over ``R = ds/dxi`` (Section III; ``xi = s`` on lines)."""
        return s / R

    def target_speed(self, R: Any, v_L: Any) -> Any:
        """``R v_L``: the speed at which eta of eq. (8) vanishes, that of a coordinated robot."""
        return R * v_L

    def speed_error(self, v: Any, R: Any, v_L: Any, ops: Ops) -> Any:
        """``eta = v - R v_L`` (eq. 8)."""
        return v - self.target_speed(R, v_L)

    def laplacian_row(self, xi_i: Any, xi_neighbours: Sequence[Any], ops: Ops) -> Any:
        """``(L xi)_i = sum_{j in J_i} (xi_i - xi_j)``, the sum in eq. (18).

        Summed as differences, not as ``|J_i| xi_i - sum xi_j``, so that it does
        not cancel when the vehicles are nearly coordinated. An empty ``J_i``
        gives 0.
        """
        total: Any = 0 * xi_i
        for xi_j in xi_neighbours:
            total = total + (xi_i - xi_j)
        return total

    def coordination_input(self, eta: Any, R: Any, laplacian_row: Any, a: Any, b: Any,
                           ops: Ops) -> Any:
        """``u = -a eta - b R (L xi)_i`` (eq. 18, i.e. eq. 16 with A = aI, B = bI)."""
        return -a * eta - b * R * laplacian_row

    def force(self, u: Any, R: Any, v_L_dot: Any, ops: Ops) -> Any:
        """``F = u + d/dt (R v_L) = u + R v_L_dot`` (eq. 9 with constant R)."""
        return u + R * v_L_dot

    def terms(self, s: Any, v: Any, R: Any, laplacian_row: Any, v_L: Any, v_L_dot: Any,
              a: Any, b: Any, ops: Ops) -> CoordinationTerms:
        """Every term of Proposition 2 for one vehicle, given ``(L xi)_i``.

        Parameters
        ----------
        s, v : scalar or expression
            Abscissa [m] and speed [m/s] of the vehicle.
        R : scalar or expression
            ``ds/dxi`` of its path [m per unit of xi]; 1 for a line.
        laplacian_row : scalar or expression
            ``(L xi)_i``, see :meth:`laplacian_row`.
        v_L, v_L_dot : scalar or expression
            Leader speed (rate of xi) and its time derivative.
        a, b : scalar or expression
            Coordination gains of eq. (18).
        ops : Ops
            Symbolic engine.

        Returns
        -------
        CoordinationTerms
        """
        xi = self.path_parameter(s, R, ops)
        eta = self.speed_error(v, R, v_L, ops)
        u = self.coordination_input(eta, R, laplacian_row, a, b, ops)
        return CoordinationTerms(xi=xi, eta=eta, u=u, F=self.force(u, R, v_L_dot, ops))


def coordination_input_matrix(L: sp.Matrix, a: Any, b: Any, radii: Sequence[Any],
                              eta: Sequence[Any], xi: Sequence[Any]) -> sp.Matrix:
    """``u = -A eta - B C^-1 L xi`` (eq. 16); ``A = a I``, ``B = b I``, ``C = diag(1/R_i)`` (11).

    Examples
    --------
    >>> a, b, R1, R2, e1, e2, x1, x2 = sp.symbols("a b R1 R2 eta1 eta2 xi1 xi2")
    >>> u = coordination_input_matrix(sp.Matrix([[1, -1], [0, 0]]), a, b, [R1, R2], [e1, e2],
    ...                               [x1, x2])
    >>> u[0], u[1]
    (-R1*b*xi1 + R1*b*xi2 - a*eta1, -a*eta2)
    """
    n = L.shape[0]
    A = a * sp.eye(n)
    B = b * sp.eye(n)
    C = sp.diag(*[1 / r for r in radii])
    return -A * sp.Matrix(eta) - B * C.inv() * L * sp.Matrix(xi)


def coordination_input_decentralized(n: int, edges: Sequence[tuple[int, int]],
                                     weights: Sequence[Any], a: Any, b: Any,
                                     radii: Sequence[Any], eta: Sequence[Any],
                                     xi: Sequence[Any],
                                     law: CoordinationLaw | None = None) -> sp.Matrix:
    """``u_i = -a eta_i - b R_i sum_{j in J_i} w_ij (xi_i - xi_j)`` (eq. 18), all vehicles.

    Built from the per-vehicle law that the simulation and the generated C code
    use (:class:`CoordinationLaw`), so claim
    C1 checks that code. ``edges`` are 1-based ``(i, j)``: j is in J_i
    (vehicle i receives xi_j). With unit weights the sum is the law's own
    ``laplacian_row``; a weight ``w_ij`` scales the term of the link ``(i, j)``.

    Examples
    --------
    >>> a, b, R1, R2, e1, e2, x1, x2 = sp.symbols("a b R1 R2 eta1 eta2 xi1 xi2")
    >>> u = coordination_input_decentralized(2, [(1, 2)], [1], a, b, [R1, R2], [e1, e2], [x1, x2])
    >>> u[0], u[1]
    (-R1*b*(xi1 - xi2) - a*eta1, -a*eta2)
    """
    law = law or CoordinationLaw()
    neighbours: list[list[tuple[int, Any]]] = [[] for _ in range(n)]
    for (i, j), w in zip(edges, weights, strict=True):
        neighbours[i - 1].append((j - 1, w))
    u = []
    for i in range(n):
        if all(w == 1 for _, w in neighbours[i]):
            row = law.laplacian_row(xi[i], [xi[j] for j, _ in neighbours[i]], SYMPY)
        else:
            row = sum((w * law.laplacian_row(xi[i], [xi[j]], SYMPY) for j, w in neighbours[i]),
                      sp.Integer(0))
        u.append(law.coordination_input(eta[i], radii[i], row, a, b, SYMPY))
    return sp.Matrix(u)
