"""Path-following gains chosen for a rate: the design half of Proposition 1, locally.

The local rate of a robot's path-following loop at speed v and curvature c_c is
``-max Re(lambda)`` of the linearisation J (:mod:`cpfkit.symbolic.linearisation`,
claim L1). Every eigenvalue lies left of ``-alpha`` exactly when ``J + alpha I`` is
Hurwitz, i.e. when the coefficients ``a1..a4`` of its characteristic polynomial
(Faddeev-LeVerrier on the CasADi graph of J) satisfy Routh-Hurwitz:

    ``a1 > 0, a3 > 0, a4 > 0, D2 = a1 a2 - a3 > 0, D3 = a3 D2 - a1^2 a4 > 0``.

These are smooth in the gains, so CasADi's ``nlpsol`` (IPOPT) maximises alpha over
``(k1, k2, k3, k4, eps0)`` subject to them at every operating point of the fleet, or
meets a target alpha with the least gain.

Actuator limit: the torque N that a unit error asks in the linearised loop is the
last row of J, ``dN/d(x_e, y_e, psi_e, r)`` (per m, m, rad and rad/s), and
``torque_max`` bounds each entry's magnitude at every operating point.

"The least gain" is the point nearest 0 in gains scaled by their bounds:
``sum (k/k_max)^2 + (k2/k2_max)^2 + (eps0_min/eps0)^2`` (a narrower boundary layer
eps0 is a higher gain ``k2/eps0`` on y_e).

The rate is local: it governs the tail of the errors once they are small, at
constant curvature. On a curve whose curvature varies it is the frozen-curvature
rate, the least over the curvatures sampled along the path.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import casadi as ca
import numpy as np

from cpfkit.errors import DesignError
from cpfkit.limits import GAIN_RANGE
from cpfkit.symbolic.control_law import PathFollowingLaw
from cpfkit.symbolic.functions import GAIN_NAMES
from cpfkit.symbolic.linearisation import linearisation_function, local_rate

__all__ = ["DEFAULT_K_MAX", "DEFAULT_K_MIN", "OperatingPoint", "PathFollowingBounds",
           "PathFollowingDesign", "characteristic_coefficients", "check_target",
           "design_path_following"]

#: Default upper bound of k1, k3, k4 [1/s] when none is given.
DEFAULT_K_MAX = 10.0
#: Default lower bound of k1, k2, k3, k4. A loop gain near 0 can still give a fast local
#: rate, through the coupling of the cascade, but it leaves that loop's own error slow
#: far from the path (the V-dot of (6) loses that term): the bound keeps every loop alive.
DEFAULT_K_MIN = 0.1
_IPOPT = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes", "ipopt.tol": 1e-10,
          "ipopt.acceptable_tol": 1e-8, "ipopt.max_iter": 1000, "ipopt.constr_viol_tol": 1e-12,
          "ipopt.bound_relax_factor": 0.0, "ipopt.honor_original_bounds": "yes"}
#: Relative margin kept above a target rate. The least-gain point lies where eigenvalues
#: meet at -alpha, where the rate moves like the square root of a change of the gains: 0.1 %
#: lets the gains be written with 6 digits.
TARGET_MARGIN = 1e-3


@dataclass(frozen=True)
class OperatingPoint:
    """A speed and curvature at which a robot follows its path once coordinated.

    Attributes
    ----------
    v : float
        ``R_i v_L`` [m/s], != 0.
    c_c : float
        Curvature [1/m].
    robots : tuple of int
        The 1-based robots that run at this point.
    """

    v: float
    c_c: float
    robots: tuple[int, ...] = ()


def check_target(target: float | None) -> None:
    """A target rate must lie in :data:`~cpfkit.limits.GAIN_RANGE` [1/s] (None: no target)."""
    if target is None:
        return
    if not (math.isfinite(target) and target > 0):
        raise DesignError(f"--target-rate must be finite and > 0 [1/s], got {target!r}")
    if not GAIN_RANGE[0] <= target <= GAIN_RANGE[1]:
        raise DesignError(f"--target-rate must be in [{GAIN_RANGE[0]:g}, {GAIN_RANGE[1]:g}] 1/s "
                          f"(limits.GAIN_RANGE: the gains that meet it must fit a scenario), "
                          f"got {target!r}")


def characteristic_coefficients(M: ca.SX) -> list[ca.SX]:
    """``[a1, ..., an]`` of ``det(lambda I - M) = lambda^n + a1 lambda^(n-1) + ... + an``.

    Faddeev-LeVerrier: ``B_1 = I``, ``a_k = -tr(M B_k) / k``, ``B_(k+1) = M B_k + a_k I``.

    Examples
    --------
    >>> [float(c) for c in characteristic_coefficients(ca.SX(ca.DM([[0, 1], [-2, -3]])))]
    [3.0, 2.0]
    """
    n = M.shape[0]
    eye = ca.SX.eye(n)
    B = eye
    coeffs = []
    for k in range(1, n + 1):
        MB = ca.mtimes(M, B)
        a = -ca.trace(MB) / k
        coeffs.append(a)
        B = MB + a * eye
    return coeffs


@dataclass(frozen=True)
class PathFollowingBounds:
    """The box and actuator limit of a path-following design.

    Attributes
    ----------
    k_min, k_max : float
        Bounds of k1, k3 and k4 [1/s]; k_min also bounds k2 from below.
    k2_max : float
        Upper bound of k2, in (0, 1] (the law needs k2 <= 1).
    eps0 : (float, float)
        The range of eps0 [m]; equal ends fix it.
    torque_max : float or None
        Most torque [N m] a unit error in x_e, y_e [m], psi_e [rad] or r [rad/s] may ask.
    """

    k_min: float = DEFAULT_K_MIN
    k_max: float = DEFAULT_K_MAX
    k2_max: float = 1.0
    eps0: tuple[float, float] = (0.5, 0.5)
    torque_max: float | None = None

    def __post_init__(self) -> None:
        for name in ("k_min", "k_max", "torque_max"):
            value = getattr(self, name)
            if value is None:
                continue
            if not (math.isfinite(value) and value >= GAIN_RANGE[0]):
                raise DesignError(f"--{name.replace('_', '-')} must be finite and >= "
                                  f"{GAIN_RANGE[0]:g} (limits.GAIN_RANGE: the gains it bounds "
                                  f"are at least that), got {value!r}")
        if not (math.isfinite(self.k2_max) and GAIN_RANGE[0] <= self.k2_max <= 1):
            raise DesignError(f"--k2-max must be in [{GAIN_RANGE[0]:g}, 1] (the law needs "
                              f"0 < k2 <= 1), got {self.k2_max!r}")
        if self.k_min > min(self.k_max, self.k2_max):
            raise DesignError(f"--k-min must be <= --k-max and --k2-max (the bounds must admit "
                              f"a gain), got k-min {self.k_min!r}, k-max {self.k_max!r}, "
                              f"k2-max {self.k2_max!r}")
        lo, hi = self.eps0
        if not (math.isfinite(lo) and math.isfinite(hi) and GAIN_RANGE[0] <= lo <= hi):
            raise DesignError(f"--eps0 must be a range LO:HI with {GAIN_RANGE[0]:g} <= LO <= HI "
                              f"[m], got {lo!r}:{hi!r}")


@dataclass(frozen=True)
class PathFollowingDesign:
    """Chosen k1..k4, eps0 and the local rates they give.

    Attributes
    ----------
    gains : dict
        ``k1, k2, k3, k4, eps0``.
    rates : tuple of float
        The local rate at each operating point (same order as ``points``).
    points : tuple of OperatingPoint
    best_rate : float
        The largest rate found within the bounds.
    target : float or None
    torque : float
        The largest ``|dN/dz_j|`` over the operating points.
    method : str
    """

    gains: dict[str, float]
    rates: tuple[float, ...]
    points: tuple[OperatingPoint, ...]
    best_rate: float
    target: float | None
    torque: float
    method: str = "nlpsol (IPOPT)"

    @property
    def rate(self) -> float:
        """The least local rate over the operating points [1/s]."""
        return min(self.rates)

    @property
    def met(self) -> bool:
        """Whether the target (or, without one, a positive rate) is reached."""
        if self.target is None:
            return self.rate > 0
        return self.rate >= self.target * (1 - 1e-12)


def _constraints(law: PathFollowingLaw | None, points: Sequence[OperatingPoint]
                 ) -> tuple[ca.SX, ca.SX, ca.SX]:
    """x = (k1, k2, k3, k4, eps0, alpha), the Routh-Hurwitz margins and the torque row."""
    x = ca.SX.sym("x", 6)
    gains = dict(zip(GAIN_NAMES, (x[i] for i in range(5)), strict=True))
    alpha = x[5]
    J = linearisation_function(law)
    hurwitz, torque = [], []
    for point in points:
        jac = J(v=point.v, c_c=point.c_c, **gains)["J"]
        a1, a2, a3, a4 = characteristic_coefficients(jac + alpha * ca.SX.eye(4))
        d2 = a1 * a2 - a3
        hurwitz += [a1, a3, a4, d2, a3 * d2 - a1 * a1 * a4]
        torque += [jac[3, j] for j in range(4)]
    return x, ca.vertcat(*hurwitz), ca.vertcat(*torque)


def _rates(points: Sequence[OperatingPoint], gains: Mapping[str, float],
           law: PathFollowingLaw | None) -> tuple[float, ...]:
    return tuple(local_rate(p.v, p.c_c, gains, law) for p in points)


def _torque(points: Sequence[OperatingPoint], gains: Mapping[str, float],
            law: PathFollowingLaw | None) -> float:
    J = linearisation_function(law)
    return max(float(np.max(np.abs(np.asarray(J(v=p.v, c_c=p.c_c, **gains)["J"])[3])))
               for p in points)


def _box(bounds: PathFollowingBounds) -> tuple[list[float], list[float]]:
    low = [bounds.k_min] * 4 + [bounds.eps0[0]]
    high = [bounds.k_max, bounds.k2_max, bounds.k_max, bounds.k_max, bounds.eps0[1]]
    return low, high


def _starts(start: Mapping[str, float], bounds: PathFollowingBounds) -> list[list[float]]:
    low, high = _box(bounds)
    given = [min(max(float(start[g]), lo), hi) for g, lo, hi in
             zip(GAIN_NAMES, low, high, strict=True)]
    middle = [(lo + hi) / 2 for lo, hi in zip(low, high, strict=True)]
    upper = [lo + 0.9 * (hi - lo) for lo, hi in zip(low, high, strict=True)]
    lower = [lo + 0.1 * (hi - lo) for lo, hi in zip(low, high, strict=True)]
    geometric = [math.sqrt(lo * hi) for lo, hi in zip(low, high, strict=True)]
    return [given, middle, upper, lower, geometric]


def _ladder(bounds: PathFollowingBounds) -> list[float]:
    """The upper bounds of nested boxes up to ``k_max``: 10, 100, ... [1/s] below it, then it."""
    return [k for k in (10.0 ** j for j in range(1, 7)) if bounds.k_min <= k < bounds.k_max] + [
        bounds.k_max]


def _gain_cost(x: Any, bounds: PathFollowingBounds) -> Any:
    """The least-gain objective of ``x = (k1, k2, k3, k4, eps0, ...)``, SX or numbers."""
    k_max, k2_max, eps0_min = bounds.k_max, bounds.k2_max, bounds.eps0[0]
    return ((x[0] / k_max) ** 2 + (x[1] / k2_max) ** 2 + (x[2] / k_max) ** 2
            + (x[3] / k_max) ** 2 + (eps0_min / x[4]) ** 2)


def _solve(points: Sequence[OperatingPoint], bounds: PathFollowingBounds,
           law: PathFollowingLaw | None, target: float | None,
           starts: list[list[float]]) -> list[dict[str, float]]:
    """Local optima of the NLP from each start (the gains only)."""
    x, hurwitz, torque = _constraints(law, points)
    g = [hurwitz]
    lbg = [0.0] * hurwitz.shape[0]
    ubg = [math.inf] * hurwitz.shape[0]
    if bounds.torque_max is not None:
        g.append(torque)
        lbg += [-bounds.torque_max] * torque.shape[0]
        ubg += [bounds.torque_max] * torque.shape[0]
    f = -x[5] if target is None else _gain_cost(x, bounds)
    solver = ca.nlpsol("cpf_path_following_design", "ipopt",
                       {"x": x, "f": f, "g": ca.vertcat(*g)}, _IPOPT)
    low, high = _box(bounds)
    a_lo, a_hi = (0.0, math.inf) if target is None else (target, target)
    found = []
    for start in starts:
        x0 = [*start, 0.0 if target is None else target]
        res = solver(x0=x0, lbx=[*low, a_lo], ubx=[*high, a_hi], lbg=lbg, ubg=ubg)
        # IPOPT's point is kept whatever its status (it may stop at its iteration limit
        # on a wide box); the caller re-evaluates every point and keeps the feasible ones
        values = np.asarray(res["x"]).ravel()[:5]
        if np.all(np.isfinite(values)):
            values = np.minimum(np.maximum(values, low), high)
            found.append(dict(zip(GAIN_NAMES, (float(v) for v in values), strict=True)))
    return found


def _feasible(points: Sequence[OperatingPoint], bounds: PathFollowingBounds,
              law: PathFollowingLaw | None, gains: Mapping[str, float]) -> bool:
    """Whether ``gains`` keep the torque limit (the box holds by construction)."""
    return bounds.torque_max is None or _torque(points, gains, law) <= bounds.torque_max * (
        1 + 1e-9)


def _least_torque(points: Sequence[OperatingPoint], bounds: PathFollowingBounds,
                  law: PathFollowingLaw | None, starts: list[list[float]]) -> float:
    """The least ``max |dN/dz_j|`` over the box (every gain there is Hurwitz, claim L1)."""
    x, _hurwitz, torque = _constraints(law, points)
    t = ca.SX.sym("t")
    solver = ca.nlpsol("cpf_least_torque", "ipopt",
                       {"x": ca.vertcat(x[:5], t), "f": t,
                        "g": ca.vertcat(t - torque, t + torque)}, _IPOPT)
    low, high = _box(bounds)
    corner = [*low[:4], high[4]]  # the least gains and the widest boundary layer
    best = _torque(points, dict(zip(GAIN_NAMES, corner, strict=True)), law)
    for start in [corner, *starts]:
        res = solver(x0=[*start, 1e3], lbx=[*low, 0.0], ubx=[*high, math.inf],
                     lbg=0.0, ubg=math.inf)
        gains = np.minimum(np.maximum(np.asarray(res["x"]).ravel()[:5], low), high)
        if np.all(np.isfinite(gains)):
            best = min(best, _torque(points, dict(zip(GAIN_NAMES, gains, strict=True)), law))
    return best


def design_path_following(points: Sequence[OperatingPoint], bounds: PathFollowingBounds,
                          start: Mapping[str, float], target: float | None = None,
                          law: PathFollowingLaw | None = None) -> PathFollowingDesign:
    """Choose k1..k4, eps0 for the fastest local rate, or for ``target`` with the least gain.

    Parameters
    ----------
    points : sequence of OperatingPoint
        Every speed and curvature the fleet runs at.
    bounds : PathFollowingBounds
    start : mapping
        The gains to start from (a scenario's), clipped into the bounds.
    target : float, optional
        alpha > 0 [1/s].
    law : PathFollowingLaw, optional

    Raises
    ------
    DesignError
        When ``torque_max`` is below the least torque per unit error any gain in the
        bounds asks.

    Examples
    --------
    >>> d = design_path_following([OperatingPoint(0.2, 0.5)], PathFollowingBounds(),
    ...                           {"k1": 1, "k2": 0.8, "k3": 1, "k4": 2, "eps0": 0.5})
    >>> round(d.rate, 4), round(d.gains["k2"], 4)  # above the floor k2 |v| / eps0 = 0.4
    (0.7249, 1.0)
    """
    points = tuple(points)
    if not points:
        raise DesignError("the design needs at least one operating point (v, c_c), got none")
    check_target(target)
    starts = _starts(start, bounds)
    if bounds.torque_max is not None:
        least = _least_torque(points, bounds, law, starts)
        if least > bounds.torque_max * (1 + 1e-9):
            raise DesignError(
                f"--torque-max {bounds.torque_max:g} excludes every admissible gain: within the "
                f"bounds a unit error asks at least {least:.6g} N m of torque")
    found: list[dict[str, float]] = []
    seeds: list[list[float]] = []
    for k_max in _ladder(bounds):  # nested boxes: a wide box's IPOPT starts from a narrow's best
        box = replace(bounds, k_max=k_max)
        tries = [*_starts(start, box), *seeds] if not seeds else [*_starts(start, box)[:1], *seeds]
        here = [g for g in _solve(points, box, law, None, tries)
                if _feasible(points, bounds, law, g)]
        if here:
            best_here = max(here, key=lambda g: min(_rates(points, g, law)))
            seeds = [[best_here[n] for n in GAIN_NAMES]]
        found += here
    if not found:
        raise DesignError("the path-following design found no gains within the bounds that "
                          "keep --torque-max: IPOPT failed from every start (narrow the box: "
                          "--k-max, --eps0)")
    rates = [min(_rates(points, g, law)) for g in found]
    k = int(np.argmax(rates))
    gains, best = found[k], rates[k]
    if target is not None and best >= target:
        aim = target * (1 + TARGET_MARGIN)
        least = [g for g in _solve(points, bounds, law, aim, [list(gains.values()), *starts])
                 if min(_rates(points, g, law)) >= target * (1 - 1e-12)
                 and _feasible(points, bounds, law, g)]
        if least:
            cost = [_gain_cost([g[n] for n in GAIN_NAMES], bounds) for g in least]
            gains = least[int(np.argmin(cost))]
    return PathFollowingDesign(
        gains=gains, rates=_rates(points, gains, law), points=points, best_rate=best,
        target=target, torque=_torque(points, gains, law))
