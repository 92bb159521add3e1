"""Path-following gains chosen for a rate: the design half of Proposition 1, locally.

The local rate of a robot's path-following loop at speed v and curvature c_c is
``-max Re(lambda)`` of the linearisation J (:mod:`cpfkit.symbolic.linearisation`,
claim L1). Every eigenvalue lies left of ``-alpha`` (or on it) exactly when the
characteristic polynomial of ``J + alpha I`` (Faddeev-LeVerrier on the CasADi graph of
J) has all its roots in the closed left half-plane, i.e. when it is a product of
real quadratics with nonnegative coefficients:

    ``det(s I - J - alpha I) = (s^2 + beta_1 s + gamma_1) (s^2 + beta_2 s + gamma_2)``,
    ``beta_k >= 0, gamma_k >= 0``

(a conjugate pair z, z* gives ``beta = -2 Re z``, ``gamma = |z|^2``; two real roots
``z1, z2 <= 0`` give ``beta = -(z1 + z2)``, ``gamma = z1 z2``; conversely the roots of
``s^2 + beta s + gamma`` have ``Re <= 0``). The factors are variables of the problem
beside the gains, tied to J by four polynomial equalities per operating point. This
form, rather than the Routh-Hurwitz determinants ``a1, a3, a4, D2 = a1 a2 - a3,
D3 = a3 D2 - a1^2 a4`` (the same set, checked by claim L1), is what the local solver
gets: the fastest gains make eigenvalues meet at ``-alpha`` (on the default fleet
with eps0 free, four at one operating point), where every shifted coefficient
vanishes and with them the Hurwitz determinants and the gradient of D3, so IPOPT
stalls short of the optimum; the factor equalities are bilinear and stay regular
there.

The search is global in its seeding and local in its polish (:func:`design_path_following`):
a Sobol sample of :data:`SAMPLE_POINTS` points of the box, log-scaled, is
evaluated in one batch (the eigenvalues of J at every point); the scenario's
gains and the :data:`LOCAL_STARTS` fastest sample points each start CasADi's
``nlpsol`` (IPOPT), which maximises alpha over ``(k1, k2, k3, k4, eps0)`` and the
factors at every operating point of the fleet, or meets a target alpha with the
least gain. Every point IPOPT returns is re-evaluated from the eigenvalues, and
the best kept. :class:`OptimumSearch` records what backs the answer: how many local
solves reached it, and the best rate of the sample. It is no proof: nothing
bounds how far the global optimum may lie above it.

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
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from scipy.stats import qmc

from cpfkit.errors import DesignError
from cpfkit.limits import GAIN_RANGE
from cpfkit.symbolic.control_law import PathFollowingLaw
from cpfkit.symbolic.functions import GAIN_NAMES
from cpfkit.symbolic.linearisation import (
    LINEAR_STATE,
    linearisation_function,
    local_eigenvalues,
    local_rate,
)

__all__ = ["AGREE_RTOL", "DEFAULT_K_MAX", "DEFAULT_K_MIN", "LOCAL_STARTS", "SAMPLE_POINTS",
           "OperatingPoint", "OptimumSearch", "PathFollowingBounds", "PathFollowingDesign",
           "characteristic_coefficients", "check_target", "design_path_following",
           "sample_box", "sampled_rates"]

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
#: Points of the Sobol sample of the box (a power of 2) that seeds the local solves.
SAMPLE_POINTS = 4096
#: Local solves of the fastest rate from the fastest points of the sample (and one more
#: from the scenario's gains).
LOCAL_STARTS = 12
#: Local solves of the least gain for a target, from the sample points that meet it with
#: the least gain (and one more from the fastest gains).
LEAST_STARTS = 6
#: A local solve reached the best when its rate is within this fraction of it: at a
#: fourfold eigenvalue the eigenvalues are computed only to about eps^(1/4) ~ 1e-4.
AGREE_RTOL = 1e-3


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


@dataclass(frozen=True)
class OptimumSearch:
    """How the best rate within the bounds was found, and what backs it.

    Attributes
    ----------
    method : str
        The solver and the problem it solved.
    proved : bool
        Whether ``best`` is proved to be the optimum (a closed form). Otherwise nothing
        bounds how far the global optimum may lie above it.
    best : float
        The best rate found [1/s], from the eigenvalues.
    starts : int
        Local solves run (0 for a closed form).
    reached : int
        How many of them ended within :data:`AGREE_RTOL` of ``best``.
    sample : int
        Points of the sample of the box that seeded them.
    seeds : str
        Which points started the local solves.
    sample_best : float or None
        The best rate at a point of the sample itself [1/s] (None: no sample, or no
        point of it keeps the actuator limit).

    Examples
    --------
    >>> OptimumSearch("closed form", True, 0.5).statement()
    'closed form: the optimum, proved'
    """

    method: str
    proved: bool
    best: float
    starts: int = 0
    reached: int = 0
    sample: int = 0
    seeds: str = ""
    sample_best: float | None = None

    def statement(self) -> str:
        """One sentence: the method and how far from the optimum the answer may be."""
        if self.proved:
            return f"{self.method}: the optimum, proved"
        sample = ("no point of the sample keeps the actuator limit" if self.sample_best is None
                  else f"the best point of the sample alone has rate {self.sample_best:.4g} 1/s")
        return (f"best of {self.starts} local solves ({self.method}) from {self.seeds}; "
                f"{self.reached} of them reached it (within {100 * AGREE_RTOL:g} %), and "
                f"{sample}. Not proved: how far the global optimum may lie above it is not "
                "bounded")

    def as_dict(self) -> dict[str, Any]:
        """Plain data (``--format json``)."""
        return {"method": self.method, "proved": self.proved, "best": self.best,
                "local_solves": self.starts, "reached_best": self.reached,
                "sample_points": self.sample, "seeds": self.seeds,
                "sample_best": self.sample_best, "statement": self.statement()}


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
    search : OptimumSearch
        How ``best_rate`` was found, and what backs it.
    method : str
        How ``gains`` were chosen: the fastest, or the least gain for the aim.
    """

    gains: dict[str, float]
    rates: tuple[float, ...]
    points: tuple[OperatingPoint, ...]
    best_rate: float
    target: float | None
    torque: float
    search: OptimumSearch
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


#: The order of the linearised loop.
_ORDER = len(LINEAR_STATE)


def _times(p: Sequence[Any], q: Sequence[Any]) -> list[Any]:
    """The coefficients of the product of two polynomials (highest power first)."""
    out: list[Any] = [0] * (len(p) + len(q) - 1)
    for i, x in enumerate(p):
        for j, y in enumerate(q):
            out[i + j] = out[i + j] + x * y
    return out


def _product(factors: Sequence[Any], n: int) -> list[Any]:
    """``[c1, ..., cn]`` of ``prod_k (s^2 + beta_k s + gamma_k)``, times ``(s + delta)`` (odd n).

    ``factors = (beta_1, gamma_1, beta_2, gamma_2, ..., delta)``, n of them.

    Examples
    --------
    >>> _product([3, 2, 1, 0], 4)  # (s^2 + 3 s + 2) (s^2 + s) = s^4 + 4 s^3 + 5 s^2 + 2 s
    [4, 5, 2, 0]
    """
    poly: list[Any] = [1]
    for k in range(n // 2):
        poly = _times(poly, [1, factors[2 * k], factors[2 * k + 1]])
    if n % 2:
        poly = _times(poly, [1, factors[n - 1]])
    return poly[1:]


def _factors(roots: np.ndarray) -> list[float]:
    """``(beta_1, gamma_1, ..., delta)`` of the monic polynomial with these roots, clipped at 0.

    Each root with Im > 0 is paired with its conjugate, the real roots in order; a root
    right of 0 (a start that misses the aim) gives a factor clipped to 0.

    Examples
    --------
    >>> _factors(np.array([-1 + 2j, -1 - 2j, -3.0, -0.5]))
    [2.0, 5.0, 3.5, 1.5]
    """
    roots = np.asarray(roots, dtype=np.complex128)
    upper = roots[roots.imag > 0]
    real = np.sort(roots[roots.imag == 0].real)
    if 2 * upper.size + real.size != roots.size:  # a pair split by rounding: all taken as real
        upper, real = upper[:0], np.sort(roots.real)
    pairs = [(-2 * z.real, z.real * z.real + z.imag * z.imag) for z in upper]
    pairs += [(-(real[i] + real[i + 1]), real[i] * real[i + 1])
              for i in range(0, real.size - 1, 2)]
    out = [max(float(v), 0.0) for pair in pairs for v in pair]
    if real.size % 2:
        out.append(max(float(-real[-1]), 0.0))
    return out


def _problem(law: PathFollowingLaw | None, points: Sequence[OperatingPoint]
             ) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
    """x = (k1, k2, k3, k4, eps0, alpha), the factors y, the equalities that tie them, the
    torque rows.

    At each point the characteristic polynomial of ``J + alpha I`` must equal the product
    of its point's factors (see the module notes).
    """
    n = _ORDER
    x = ca.SX.sym("x", len(GAIN_NAMES) + 1)
    gains = dict(zip(GAIN_NAMES, (x[i] for i in range(len(GAIN_NAMES))), strict=True))
    alpha = x[len(GAIN_NAMES)]
    y = ca.SX.sym("y", n * len(points))
    J = linearisation_function(law)
    match, torque = [], []
    for k, point in enumerate(points):
        jac = J(v=point.v, c_c=point.c_c, **gains)["J"]
        coeffs = characteristic_coefficients(jac + alpha * ca.SX.eye(n))
        product = _product([y[n * k + j] for j in range(n)], n)
        match += [c - f for c, f in zip(coeffs, product, strict=True)]
        torque += [jac[n - 1, j] for j in range(n)]
    return x, y, ca.vertcat(*match), ca.vertcat(*torque)


def sample_box(bounds: PathFollowingBounds, count: int = SAMPLE_POINTS) -> np.ndarray:
    """``count`` points of the box, rows ``(k1, k2, k3, k4, eps0)``: a Sobol sample, log-scaled.

    The unscrambled Sobol sequence (deterministic) mapped by ``lo (hi / lo)^u``, so that
    each decade of a gain is sampled alike; its first point is the lower corner.

    Raises
    ------
    DesignError
        When ``count`` is not a power of 2 (a Sobol sample's balance needs one).

    Examples
    --------
    >>> np.round(sample_box(PathFollowingBounds(eps0=(0.5, 0.5)), 4)[:2], 6).tolist()
    [[0.1, 0.1, 0.1, 0.1, 0.5], [1.0, 0.316228, 1.0, 1.0, 0.5]]
    """
    whole = isinstance(count, int | np.integer) and not isinstance(count, bool)
    m = round(math.log2(count)) if whole and count >= 1 else -1
    if m < 0 or 2 ** m != count:
        raise DesignError(f"the sample of the box must have a power of 2 points, got {count!r}")
    low, high = (np.asarray(v, dtype=float) for v in _box(bounds))
    u = qmc.Sobol(len(GAIN_NAMES), scramble=False).random_base2(m)
    return low * (high / low) ** u


def sampled_rates(points: Sequence[OperatingPoint], gains: np.ndarray,
                  law: PathFollowingLaw | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The least local rate over ``points`` and the largest ``|dN/dz_j|``, per row of ``gains``.

    One batch: J at every row and point by a mapped CasADi Function (the same J as
    :func:`~cpfkit.symbolic.linearisation.local_rate`), its eigenvalues by numpy.

    Parameters
    ----------
    points : sequence of OperatingPoint
    gains : numpy.ndarray
        Rows ``(k1, k2, k3, k4, eps0)``.
    law : PathFollowingLaw, optional

    Returns
    -------
    rate, torque : numpy.ndarray
        [1/s] and [N m per unit error]; a row whose J is not finite gets ``-inf`` and ``inf``.
    """
    gains = np.atleast_2d(np.asarray(gains, dtype=float))
    m, n = gains.shape[0], _ORDER
    J = linearisation_function(law).map(m)
    columns = {g: gains[:, i][None, :] for i, g in enumerate(GAIN_NAMES)}
    rate = np.full(m, np.inf)
    torque = np.zeros(m)
    for point in points:
        flat = np.asarray(J(v=np.full((1, m), point.v), c_c=np.full((1, m), point.c_c),
                            **columns)["J"], dtype=float)
        jac = flat.reshape(n, m, n).transpose(1, 0, 2)  # J's blocks side by side
        finite = np.all(np.isfinite(jac), axis=(1, 2))
        here = np.full(m, -np.inf)
        here[finite] = -np.max(np.linalg.eigvals(jac[finite]).real, axis=1)
        rate = np.minimum(rate, here)
        torque = np.maximum(torque, np.where(finite, np.max(np.abs(jac[:, n - 1]), axis=1),
                                             np.inf))
    return rate, torque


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


def _given(start: Mapping[str, float], bounds: PathFollowingBounds) -> list[float]:
    """The gains of ``start`` clipped into the box."""
    low, high = _box(bounds)
    return [min(max(float(start[g]), lo), hi) for g, lo, hi in
            zip(GAIN_NAMES, low, high, strict=True)]


def _gain_cost(x: Any, bounds: PathFollowingBounds) -> Any:
    """The least-gain objective of ``x = (k1, k2, k3, k4, eps0, ...)``, SX or numbers."""
    k_max, k2_max, eps0_min = bounds.k_max, bounds.k2_max, bounds.eps0[0]
    return ((x[0] / k_max) ** 2 + (x[1] / k2_max) ** 2 + (x[2] / k_max) ** 2
            + (x[3] / k_max) ** 2 + (eps0_min / x[4]) ** 2)


def _polish(points: Sequence[OperatingPoint], bounds: PathFollowingBounds,
            law: PathFollowingLaw | None, aim: float | None,
            starts: Sequence[Sequence[float]]) -> list[dict[str, float]]:
    """Local optima of the NLP from each start (the gains only, clipped into the box).

    Without ``aim``, the largest alpha; with one, alpha fixed there and the least gain.
    Each start's factors come from its own eigenvalues shifted by its alpha.
    """
    x, y, match, torque = _problem(law, points)
    g = [match]
    lbg = [0.0] * match.shape[0]
    ubg = [0.0] * match.shape[0]
    if bounds.torque_max is not None:
        g.append(torque)
        lbg += [-bounds.torque_max] * torque.shape[0]
        ubg += [bounds.torque_max] * torque.shape[0]
    f = -x[len(GAIN_NAMES)] if aim is None else _gain_cost(x, bounds)
    solver = ca.nlpsol("cpf_path_following_design", "ipopt",
                       {"x": ca.vertcat(x, y), "f": f, "g": ca.vertcat(*g)}, _IPOPT)
    low, high = _box(bounds)
    a_lo, a_hi = (0.0, math.inf) if aim is None else (aim, aim)
    n_y = y.shape[0]
    found = []
    for start in starts:
        gains = dict(zip(GAIN_NAMES, (float(v) for v in start), strict=True))
        alpha = max(0.0, min(_rates(points, gains, law))) if aim is None else aim
        y0 = [v for p in points
              for v in _factors(local_eigenvalues(p.v, p.c_c, gains, law) + alpha)]
        res = solver(x0=[*gains.values(), alpha, *y0], lbx=[*low, a_lo, *[0.0] * n_y],
                     ubx=[*high, a_hi, *[math.inf] * n_y], lbg=lbg, ubg=ubg)
        # IPOPT's point is kept whatever its status (it may stop at its iteration limit
        # on a wide box); the caller re-evaluates every point and keeps the feasible ones
        values = np.asarray(res["x"]).ravel()[:len(GAIN_NAMES)]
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
                  law: PathFollowingLaw | None, starts: Sequence[Sequence[float]]
                  ) -> tuple[float, list[float]]:
    """The least ``max |dN/dz_j|`` over the box and gains that ask it (every gain there is
    Hurwitz, claim L1)."""
    x, _y, _match, torque = _problem(law, points)
    t = ca.SX.sym("t")
    solver = ca.nlpsol("cpf_least_torque", "ipopt",
                       {"x": ca.vertcat(x[:len(GAIN_NAMES)], t), "f": t,
                        "g": ca.vertcat(t - torque, t + torque)}, _IPOPT)
    low, high = _box(bounds)
    corner = [*low[:4], high[4]]  # the least gains and the widest boundary layer
    best = (_torque(points, dict(zip(GAIN_NAMES, corner, strict=True)), law), corner)
    for start in [corner, *starts]:
        res = solver(x0=[*start, 1e3], lbx=[*low, 0.0], ubx=[*high, math.inf],
                     lbg=0.0, ubg=math.inf)
        gains = np.minimum(np.maximum(np.asarray(res["x"]).ravel()[:len(GAIN_NAMES)], low),
                           high)
        if np.all(np.isfinite(gains)):
            here = _torque(points, dict(zip(GAIN_NAMES, gains, strict=True)), law)
            if here < best[0]:
                best = (here, [float(v) for v in gains])
    return best


def _same(g: Mapping[str, float], h: Mapping[str, float]) -> bool:
    """Whether two gains are one point (to 1e-4, relative)."""
    return all(abs(g[n] - h[n]) <= 1e-4 * abs(h[n]) for n in GAIN_NAMES)


def _least_gain(points: Sequence[OperatingPoint], bounds: PathFollowingBounds,
                law: PathFollowingLaw | None, target: float, fastest: Sequence[dict[str, float]],
                sample: np.ndarray, rates: np.ndarray, keeps: np.ndarray
                ) -> tuple[dict[str, float], str]:
    """The gains of least :func:`_gain_cost` that meet ``target``, and how they were found.

    IPOPT with alpha fixed :data:`TARGET_MARGIN` above the target, from the fastest gains
    (``fastest[0]``), the other local optima of the fastest rate that meet that aim
    (``fastest[1:]``) and the sample points that do, up to :data:`LEAST_STARTS` of each,
    the least gain first. Every start stands too: the fastest gains meet the target.
    """
    aim = target * (1 + TARGET_MARGIN)

    def cost(g: Mapping[str, float]) -> float:
        return float(_gain_cost([g[n] for n in GAIN_NAMES], bounds))

    others: list[dict[str, float]] = []
    for g in sorted((g for g in fastest[1:] if min(_rates(points, g, law)) >= aim), key=cost):
        if not any(_same(g, h) for h in [fastest[0], *others]):  # one start per local optimum
            others.append(g)
    meets = np.flatnonzero(keeps & (rates >= aim))
    cheapest = meets[np.argsort(_gain_cost(sample[meets].T, bounds), kind="stable")][
        :LEAST_STARTS]
    tries = [fastest[0], *others[:LEAST_STARTS],
             *(dict(zip(GAIN_NAMES, (float(v) for v in sample[i]), strict=True))
               for i in cheapest)]
    found = [*_polish(points, bounds, law, aim, [list(g.values()) for g in tries]), *tries]
    least = [g for g in found if min(_rates(points, g, law)) >= target * (1 - 1e-12)
             and _feasible(points, bounds, law, g)]
    how = (f"nlpsol (IPOPT), {len(tries)} local solve{'s' if len(tries) > 1 else ''} of the "
           f"least gain, alpha fixed {100 * TARGET_MARGIN:g} % above the aim, from the fastest "
           f"gains, {len(others[:LEAST_STARTS])} other local optima and {cheapest.size} sample "
           "points that meet it")
    return min(least, key=cost), how


def design_path_following(points: Sequence[OperatingPoint], bounds: PathFollowingBounds,
                          start: Mapping[str, float], target: float | None = None,
                          law: PathFollowingLaw | None = None) -> PathFollowingDesign:
    """Choose k1..k4, eps0 for the fastest local rate, or for ``target`` with the least gain.

    The fastest: IPOPT on the factorised Hurwitz conditions (module notes) from the
    scenario's gains and the :data:`LOCAL_STARTS` fastest points of a
    :data:`SAMPLE_POINTS`-point Sobol sample of the box (:func:`sample_box`), every
    result re-evaluated from the eigenvalues; the best is kept (``search`` says what
    backs it). A target at or below that best is then met with the least gain.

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
    given = _given(start, bounds)
    sample = sample_box(bounds)
    rates, torques = sampled_rates(points, sample, law)
    seeds, named = [given], "the scenario's gains"
    if bounds.torque_max is None:
        keeps = np.ones(rates.size, dtype=bool)
    else:
        keeps = torques <= bounds.torque_max * (1 + 1e-9)
        least, least_gains = _least_torque(points, bounds, law,
                                           [given, *sample[np.argsort(torques)[:2]]])
        if least > bounds.torque_max * (1 + 1e-9):
            raise DesignError(
                f"--torque-max {bounds.torque_max:g} excludes every admissible gain: within the "
                f"bounds a unit error asks at least {least:.6g} N m of torque")
        seeds.append(least_gains)
        named += ", the gains of least torque"
    fastest = np.flatnonzero(keeps)[np.argsort(-rates[keeps], kind="stable")][:LOCAL_STARTS]
    seeds += [list(sample[i]) for i in fastest]
    solved = [g for g in _polish(points, bounds, law, None, seeds)
              if _feasible(points, bounds, law, g)]
    method = "nlpsol (IPOPT), the fastest of the local solves"
    # the sample's fastest point is a design too (kept should every local solve end worse)
    found = [*solved, *(dict(zip(GAIN_NAMES, (float(v) for v in sample[i]), strict=True))
                        for i in fastest[:1])]
    if not found:
        raise DesignError("the path-following design found no gains within the bounds that "
                          "keep --torque-max: IPOPT failed from every start (narrow the box: "
                          "--k-max, --eps0)")
    found_rates = [min(_rates(points, g, law)) for g in found]
    k = int(np.argmax(found_rates))
    gains, best = found[k], found_rates[k]
    search = OptimumSearch(
        method="IPOPT on the factorised Hurwitz conditions", proved=False, best=best,
        starts=len(seeds),
        reached=sum(r >= best * (1 - AGREE_RTOL) for r in found_rates[:len(solved)]),
        sample=sample.shape[0],
        seeds=f"{named} and the {fastest.size} fastest points of a {sample.shape[0]}-point "
              "Sobol sample of the box (log-scaled)",
        sample_best=(float(np.max(rates[keeps]))
                     if np.any(keeps) and np.isfinite(np.max(rates[keeps])) else None))
    if target is not None and best >= target:
        gains, method = _least_gain(points, bounds, law, target, [gains, *solved], sample,
                                    rates, keeps)
    return PathFollowingDesign(
        gains=gains, rates=_rates(points, gains, law), points=points, best_rate=best,
        target=target, torque=_torque(points, gains, law), search=search, method=method)
