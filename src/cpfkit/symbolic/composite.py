"""Composite paths: chains of lines, arcs and clothoid-like transitions.

Lines and arcs are exact, in their arc length; a transition is the quintic, in
its own parameter, that matches the end points, headings and curvatures of the
clothoid of the same length and curvature change. The piece at tau is found by
binary search in the generated C (a CasADi interpolant) and its data are read
from a constant table.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from cpfkit.errors import ScenarioError
from cpfkit.symbolic.backend import CASADI
from cpfkit.symbolic.curve import JOINT_ATOL, Curve
from cpfkit.symbolic.path import arc_position

__all__ = ["CLOSURE_RTOL", "PIECE_KINDS", "CompositeCurve", "Piece"]


#: Kinds of the pieces of a composite path.
PIECE_KINDS = ("line", "arc", "transition")
#: Data of one piece of a composite path, looked up by piece index in the generated code:
#: start parameter, is-polynomial flag, the constant-curvature start pose and curvature, and
#: the 12 coefficients of the quintic of a transition (x then y, lowest power first).
_PIECE_DATA = 2 + 4 + 12
#: A composite path closes when its end point is this close to its start (relative to its
#: length) and its end heading is the start heading (mod 2 pi) to this many radians.
CLOSURE_RTOL = 1e-9


@dataclass(frozen=True)
class Piece:
    """One piece of a :class:`CompositeCurve`.

    ``line``: ``length`` [m]. ``arc``: ``radius`` [m] and signed ``angle`` [rad]
    (> 0 turns left, counter-clockwise). ``transition``: ``length`` [m] over which
    the curvature goes from that of the previous piece to ``curvature`` [1/m],
    as a clothoid would; the piece is the quintic that matches the clothoid's
    end points, headings and curvatures (a G2 join at both ends; its dc_c/ds is
    not continuous there, so N jumps at its ends).
    """

    kind: str
    length: float = 0.0
    radius: float = 0.0
    angle: float = 0.0
    curvature: float = 0.0


def _unit(h: float) -> np.ndarray:
    return np.array([math.cos(h), math.sin(h)])


def _normal(h: float) -> np.ndarray:
    return np.array([-math.sin(h), math.cos(h)])


def _clothoid_end(p0: np.ndarray, h0: float, k0: float, k1: float, length: float
                  ) -> tuple[np.ndarray, float]:
    """End point and heading of the clothoid from (p0, h0) whose curvature goes k0 -> k1."""
    nodes, weights = np.polynomial.legendre.leggauss(64)
    sigma = length / 2 * (nodes + 1)
    heading = h0 + k0 * sigma + (k1 - k0) * sigma ** 2 / (2 * length)
    step = length / 2 * np.array([np.cos(heading) @ weights, np.sin(heading) @ weights])
    return p0 + step, h0 + (k0 + k1) * length / 2


def _quintic(p0: np.ndarray, h0: float, k0: float, p1: np.ndarray, h1: float, k1: float,
             length: float) -> np.ndarray:
    """Coefficients (6, 2), lowest power first, of the quintic q(u) on [0, length] with
    q, q' (unit) and q'' (curvature times the normal) given at both ends."""
    rows = []
    for u, order in ((0.0, 0), (0.0, 1), (0.0, 2), (length, 0), (length, 1), (length, 2)):
        rows.append([0.0 if j < order else math.factorial(j) / math.factorial(j - order)
                     * u ** (j - order) for j in range(6)])
    rhs = np.array([p0, _unit(h0), k0 * _normal(h0), p1, _unit(h1), k1 * _normal(h1)])
    return np.linalg.solve(np.array(rows), rhs)


@dataclass(frozen=True, eq=False)
class CompositeCurve(Curve):
    """A chain of lines, arcs and clothoid-like transitions, joined with continuous heading.

    Lines and arcs are exact, in their arc length; a transition is a quintic in
    its own parameter (see :class:`Piece`). The piece at tau is found by binary
    search (a CasADi interpolant, O(log m)), and its data are read from a table.

    Where the curvature jumps (a line meeting an arc) the torque N jumps, and
    where dc_c/ds jumps (the ends of a transition) N jumps too: :meth:`joints`
    lists them, and the reports state them.

    Parameters
    ----------
    start : (float, float)
        First point [m].
    heading : float
        Heading at the start [rad].
    pieces : sequence of Piece
        At least one.
    closed : bool
        The chain must then end where it starts, with the same heading.
    """

    start: tuple[float, float]
    heading: float
    pieces: tuple[Piece, ...]
    closed: bool = False
    name: str = field(default="path", compare=False)

    def __post_init__(self) -> None:
        name = self.name
        pieces = tuple(self.pieces)
        if not pieces:
            raise ScenarioError(f"{name}.pieces must list at least one piece, got none")
        p = np.array(self.start, dtype=float)
        h, k, u = float(self.heading), 0.0, 0.0
        rows, ends = [], []
        for j, piece in enumerate(pieces):
            where = f"{name}.pieces[{j}]"
            if not isinstance(piece, Piece) or piece.kind not in PIECE_KINDS:
                raise ScenarioError(f"{where}.type must be one of "
                                    f"{', '.join(map(repr, PIECE_KINDS))}, got {piece!r}")
            if piece.kind == "arc":
                if not (math.isfinite(piece.radius) and piece.radius > 0):
                    raise ScenarioError(f"{where}.radius must be finite and > 0, got "
                                        f"{piece.radius!r}")
                if not (math.isfinite(piece.angle) and piece.angle != 0):
                    raise ScenarioError(f"{where}.angle must be finite and != 0, got "
                                        f"{piece.angle!r}")
                length, kappa = piece.radius * abs(piece.angle), math.copysign(
                    1 / piece.radius, piece.angle)
            else:
                length = piece.length
                if not (math.isfinite(length) and length > 0):
                    raise ScenarioError(f"{where}.length must be finite and > 0, got "
                                        f"{length!r}")
                kappa = 0.0
            if piece.kind == "transition":
                if not math.isfinite(piece.curvature):
                    raise ScenarioError(f"{where}.curvature must be finite, got "
                                        f"{piece.curvature!r}")
                p1, h1 = _clothoid_end(p, h, k, piece.curvature, length)
                coef = _quintic(p, h, k, p1, h1, piece.curvature, length)
                rows.append([u, 1.0, *p, h, 0.0, *coef[:, 0], *coef[:, 1]])
                ends.append((k, piece.curvature))
                p, h, k = p1, h1, piece.curvature
            else:
                rows.append([u, 0.0, *p, h, kappa, *np.zeros(12)])
                ends.append((kappa, kappa))
                chord = length * np.sinc(kappa * length / (2 * math.pi))
                p = p + chord * _unit(h + kappa * length / 2)
                h, k = h + kappa * length, kappa
            u += length
        object.__setattr__(self, "pieces", pieces)
        object.__setattr__(self, "_table", np.array(rows))
        object.__setattr__(self, "_ends", tuple(ends))
        object.__setattr__(self, "_total", u)
        if self.closed:
            gap = float(np.hypot(*(p - np.array(self.start))))
            turn = (h - self.heading + math.pi) % (2 * math.pi) - math.pi
            if gap > CLOSURE_RTOL * u or abs(turn) > 1e-9:
                raise ScenarioError(
                    f"{name} must end where it starts, with the same heading (closed = true), "
                    f"got an end {gap:.3g} m from the start, heading off by {turn:.3g} rad")
        self.check_regular(name)

    @property
    def domain(self) -> tuple[float, float]:
        return (0.0, float(self._total))  # type: ignore[attr-defined]

    @property
    def kind(self) -> str:
        return "composite"

    @property
    def segments(self) -> int:
        """Number of pieces."""
        return len(self.pieces)

    def breakpoints(self) -> np.ndarray:
        table = self._table  # type: ignore[attr-defined]
        return np.append(table[:, 0], self._total)  # type: ignore[attr-defined]

    def describe(self) -> dict[str, Any]:
        return {"kind": "composite", "closed": self.closed, "start": list(self.start),
                "heading": self.heading,
                "pieces": [vars(p) for p in self.pieces]}

    def joints(self) -> list[tuple[float, str]]:
        """``(tau, what)`` of each joint where c_c or dc_c/ds jumps (so N jumps there)."""
        out = []
        ends = self._ends  # type: ignore[attr-defined]
        pairs = list(zip(ends[:-1], ends[1:], self.pieces[:-1], self.pieces[1:], strict=True))
        starts = self.breakpoints()[1:-1]
        if self.closed:
            pairs.append((ends[-1], ends[0], self.pieces[-1], self.pieces[0]))
            starts = np.append(starts, 0.0)
        for tau, ((_, k_end), (k_start, _), a, b) in zip(starts, pairs, strict=True):
            if abs(k_end - k_start) > JOINT_ATOL:
                out.append((float(tau), f"{a.kind} -> {b.kind}: c_c jumps from {k_end:.4g} "
                                        f"to {k_start:.4g} 1/m"))
            elif "transition" in (a.kind, b.kind):
                out.append((float(tau), f"{a.kind} -> {b.kind}: dc_c/ds jumps"))
        if not self.closed and abs(ends[-1][1]) > JOINT_ATOL:
            out.append((float(self._total), f"end of {self.pieces[-1].kind}: c_c jumps from "  # type: ignore[attr-defined]
                                            f"{ends[-1][1]:.4g} to 0 on the straight beyond"))
        return out

    def _jet_inside(self, tau: ca.MX) -> list[ca.MX]:
        table = self._table  # type: ignore[attr-defined]
        m = table.shape[0]
        index = ca.interpolant("cpf_piece_index", "linear", [self.breakpoints().tolist()],
                               [float(v) for v in range(m + 1)], {"lookup_mode": ["binary"]})
        padded = np.vstack([table, table[-1:]])  # index m - 1 then sits on a grid point
        data = ca.interpolant("cpf_piece_data", "linear", [[float(v) for v in range(m + 1)]],
                              padded.ravel().tolist(), {"lookup_mode": ["exact"]})
        k = ca.fmin(ca.fmax(ca.floor(index(tau)), 0), m - 1)
        row = ca.vertsplit(data(k))
        u_sym = ca.MX.sym("u")
        u = tau - row[0]
        poly = [sum(row[6 + a * 6 + j] * u_sym ** j for j in range(6)) for a in (0, 1)]
        q = ca.vertcat(*poly)
        d1 = ca.jacobian(q, u_sym)
        d2 = ca.jacobian(d1, u_sym)
        d3 = ca.jacobian(d2, u_sym)
        poly_jet = ca.substitute([q, d1, d2, d3], [u_sym], [u])
        x0, y0, h0, kappa = row[2:6]
        h = h0 + kappa * u
        tangent = ca.vertcat(ca.cos(h), ca.sin(h))
        normal = ca.vertcat(-ca.sin(h), ca.cos(h))
        arc_jet = [ca.vertcat(*arc_position(u, x0, y0, h0, kappa, CASADI)), tangent,
                   kappa * normal, -kappa ** 2 * tangent]
        return [ca.if_else(row[1], a, b) for a, b in zip(poly_jet, arc_jet, strict=True)]
