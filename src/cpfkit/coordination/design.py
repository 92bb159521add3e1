"""Coordination gains (a, b) chosen for a rate: the design half of Proposition 2.

The rate of the coordination loop is ``-max Re(lambda)`` over the eigenvalues of
A_cl (20): ``-a`` and the roots of ``lambda^2 + a lambda + b mu``, mu in sigma(L11)
(claim C2). :func:`design_coordination` maximises it over the box
``0 < a <= a_max``, ``0 < b <= b_max``, or meets a target with the least gain.

Actuator limit: with ``u_i = -a eta_i - b R_i (L xi)_i`` (18), a unit error
``xi_i - xi_j = 1`` on each of robot i's links asks the force ``b R_i d_i`` (d_i its
weighted out-degree), so ``--force-max F`` caps b at ``F / max_i(R_i d_i)``.

Two ways to the optimum:

* **Real spectrum** (every mu real): closed form. Each mu gives the slow root
  ``(-a + sqrt(a^2 - 4 b mu)) / 2`` until ``b mu = a^2/4``, and ``-a/2`` beyond, so the
  best rate with ``a <= a_max`` and ``b <= b_cap`` is ``a_max / 2`` at
  ``b = a_max^2 / (4 mu_min)`` when that b is allowed, else ``sqrt(b_cap mu_min)`` at
  ``a = 2 sqrt(b_cap mu_min)``. A target alpha is met with the least gains by
  ``a = 2 alpha``, ``b = alpha^2 / mu_min`` (both are needed: ``a >= 2 alpha`` and
  ``q = alpha^2 - a alpha + b mu_min >= 0``). Each is critical damping: the slowest
  eigenvalue is a double root, defective, so the errors decay like
  ``(1 + rate t) e^(-rate t)``. It is the optimum, proved: the two roots of each mu sum
  to ``-a``, so the slower is never left of ``-a/2``, and multiply to ``b mu``, which is
  at least ``rate^2`` whether they are real (both left of ``-rate``) or a pair (modulus
  at least ``a/2``); so ``rate <= min(a_max / 2, sqrt(b_cap mu_min))``, which the closed
  form attains.
* **Complex spectrum**: CasADi's ``nlpsol`` (IPOPT) on the exact conditions of claim
  C5 (:mod:`cpfkit.coordination.rate`), smooth polynomials in ``(a, b, alpha)``:
  maximise alpha subject to ``p = a - 2 alpha >= 0``, ``Re q >= 0`` and
  ``p^2 Re q - Im(q)^2 >= 0`` for every mu. A grid of (a, b), log-spaced over many
  decades below the bounds and linear near them, is evaluated in one batch; IPOPT
  starts from :data:`SEED_PEAKS` of its points (its best local maxima, then its best
  other points, apart from each other), every point it returns is re-evaluated
  from the eigenvalues whatever its status, and the best of these and of the grid
  is kept. One start is not enough: from the grid's best point alone IPOPT can end in
  a lower local maximum, drift to the degenerate point a = b = 0, or stop with a
  failure status at the optimum itself (a defective eigenvalue of L11 that rounding
  splits into a nearly real cluster). :class:`OptimumSearch` records what backs the
  answer; it is not a proof.

"The least gain" is the point nearest 0 in gains scaled by their bounds,
``(a / a_max)^2 + (b / b_cap)^2``; in a real spectrum it is the point above,
whatever the scaling.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from scipy.ndimage import maximum_filter
from scipy.optimize import minimize_scalar

from cpfkit.coordination.closed_loop import closed_loop_eigenvalues, spectral_abscissa
from cpfkit.coordination.rate import b_interval_for_rate, rate_gap, shifted_coefficients
from cpfkit.errors import DesignError
from cpfkit.graph.digraph import Digraph
from cpfkit.graph.reachability import globally_reachable_vertices, strong_components
from cpfkit.graph.spectrum import laplacian_spectrum
from cpfkit.limits import GAIN_RANGE
from cpfkit.symbolic.path_design import AGREE_RTOL, OptimumSearch, check_target

__all__ = ["DEFAULT_A_MAX", "DEFAULT_B_MAX", "IPOPT_OPTIONS", "CoordinationBounds",
           "CoordinationDesign", "coordination_rate", "design_coordination", "rate_grid"]

#: Default bound of a [1/s] when none is given: the rate cannot exceed a/2.
DEFAULT_A_MAX = 10.0
#: Default bound of b [1/s^2 per unit of xi].
DEFAULT_B_MAX = 10.0
#: IPOPT, silent (the result is read from the solver's stats, never from its log).
IPOPT_OPTIONS = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes",
                 "ipopt.tol": 1e-12, "ipopt.acceptable_tol": 1e-10, "ipopt.max_iter": 500,
                 "ipopt.constr_viol_tol": 1e-13, "ipopt.bound_relax_factor": 0.0,
                 "ipopt.honor_original_bounds": "yes"}
#: Points per side of the grid that seeds IPOPT.
SEED_GRID = 64
#: IPOPT starts from this many of the grid's best local maxima.
SEED_PEAKS = 8
#: Two local maxima of the grid closer than this many points (in a and in b) count as one.
PEAK_SEPARATION = 2
#: IPOPT starts with alpha this fraction of the seed's rate: strictly inside C5's conditions
#: (started on them, where they are all active, it can drift to the degenerate point a = b = 0).
START_ALPHA = 0.9
#: |Im mu| below this fraction of |mu| counts as a real eigenvalue of L11.
REAL_RTOL = 1e-12
#: b of critical damping is raised by this factor: the double root then splits into a
#: complex pair with real part exactly -a/2, never into two real roots a rounding apart.
CRITICAL = 1 + 1e-12
#: Points of the grid in a of the least-gain search.
LEAST_GRID = 2000
#: The least b is taken this far inside C5's open interval (as a fraction of its width).
INSIDE = 1e-6
#: Relative margin kept above a target rate, so that rounding never leaves it just below.
TARGET_MARGIN = 1e-5


def coordination_rate(l11_mu: np.ndarray, a: float, b: float) -> float:
    """``-max Re(lambda)`` over A_cl's eigenvalues: the rate of the coordination loop [1/s].

    Examples
    --------
    >>> mu = np.array([1.5 + 0.8660254037844386j, 1.5 - 0.8660254037844386j])
    >>> round(coordination_rate(mu, 2.0, 1.0), 12)  # L (21), a = 2, b = 1
    0.5
    """
    return -spectral_abscissa(closed_loop_eigenvalues(l11_mu, a, b))


def rate_grid(l11_mu: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The rate at every ``(a[i], b[j])`` of a grid: ``min(a, (a - Re sqrt(a^2 - 4 b mu)) / 2)``.

    Vectorised over the grid (a column and a row broadcast to a matrix), for the
    seed of the optimiser and for plots.
    """
    a = np.asarray(a, dtype=float)[:, None]
    b = np.asarray(b, dtype=float)[None, :]
    rate = np.broadcast_to(a, (a.shape[0], b.shape[1])).copy()
    for mu in _distinct(l11_mu):
        slow = (a - np.sqrt(a * a - 4 * b * mu + 0j).real) / 2
        np.minimum(rate, slow, out=rate)
    return rate


def _distinct(l11_mu: np.ndarray) -> np.ndarray:
    """One of each conjugate pair (Im >= 0), repeated values once."""
    mu = np.asarray(l11_mu, dtype=np.complex128)
    mu = mu.real + 1j * np.abs(mu.imag)
    return np.unique(np.round(mu, 14))


@dataclass(frozen=True)
class CoordinationBounds:
    """The box and actuator limit of a coordination design.

    Attributes
    ----------
    a_max, b_max : float
        Upper bounds of a and b (both > 0; the lower bound is 0, open).
    force_max : float or None
        Most force [N] a unit error ``xi_i - xi_j = 1`` on each link may ask: ``b R_i d_i``.
    """

    a_max: float = DEFAULT_A_MAX
    b_max: float = DEFAULT_B_MAX
    force_max: float | None = None

    def __post_init__(self) -> None:
        for name in ("a_max", "b_max", "force_max"):
            value = getattr(self, name)
            if value is None and name == "force_max":
                continue
            option = f"--{name.replace('_', '-')}"
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise DesignError(f"{option} must be finite and > 0 (it bounds a gain or "
                                  f"actuator that must be > 0), got {value!r}")
            if name != "force_max" and not GAIN_RANGE[0] <= value <= GAIN_RANGE[1]:
                raise DesignError(f"{option} must be in [{GAIN_RANGE[0]:g}, {GAIN_RANGE[1]:g}] "
                                  f"(limits.GAIN_RANGE, the gains a scenario admits), "
                                  f"got {value!r}")

    def b_cap(self, radii: Sequence[float], out_degree: np.ndarray) -> tuple[float, str]:
        """The largest allowed b and what sets it (``"b_max"`` or ``"force_max"``)."""
        if self.force_max is None:
            return self.b_max, "b_max"
        demand = max(float(r) * float(d) for r, d in zip(radii, out_degree, strict=True))
        if demand <= 0 or self.force_max / demand >= self.b_max:
            return self.b_max, "b_max"
        return self.force_max / demand, "force_max"


@dataclass(frozen=True)
class CoordinationDesign:
    """Chosen (a, b) and the rate of A_cl they give.

    Attributes
    ----------
    a, b : float
    rate : float
        ``-max Re(lambda)`` over A_cl with these gains, from its eigenvalues.
    best_rate : float
        The largest rate within the bounds (equal to ``rate`` when maximising).
    target : float or None
        The target rate, when one was asked.
    method : str
        ``"closed form"`` (real spectrum), ``"nlpsol (IPOPT)"`` (the fastest, complex
        spectrum) or the least-gain search on C5's interval (a target, complex spectrum).
    b_cap : float
        The bound b had: ``b_max``, or lower when ``force_max`` binds.
    b_limit : str
        What set ``b_cap``.
    defective : bool
        Whether the slowest eigenvalue is a double root (critical damping): the
        errors then decay like ``(1 + rate t) e^(-rate t)``.
    eigenvalues : numpy.ndarray
        Those of A_cl.
    force : float
        ``b max_i R_i d_i``: the force a unit error on every link asks.
    search : OptimumSearch
        How ``best_rate`` was found, and what backs it.
    """

    a: float
    b: float
    rate: float
    best_rate: float
    target: float | None
    method: str
    b_cap: float
    b_limit: str
    defective: bool
    eigenvalues: np.ndarray
    force: float
    search: OptimumSearch

    @property
    def met(self) -> bool:
        """Whether the target (or, without one, a positive rate) is reached."""
        if self.target is None:
            return self.rate > 0
        return self.rate >= self.target * (1 - 1e-12)


def _check_graph(graph: Digraph) -> None:
    comps = strong_components(graph)
    if not globally_reachable_vertices(graph, comps):
        sinks = [comps.members(int(k)) for k in np.flatnonzero(comps.sink)]
        raise DesignError(
            f"graph: no globally reachable vertex (it has {len(sinks)} groups that receive "
            f"from no one outside: {', '.join(str(list(s)) for s in sinks)}), so 0 is a "
            "repeated eigenvalue of L and A_cl has the eigenvalue 0 for every a and b: the "
            "disagreement between those groups never decays and no rate exists")


def _closed_form(mu_min: float, a_max: float, b_cap: float, target: float | None
                 ) -> tuple[float, float, float]:
    """(a, b, best rate) for a real spectrum (see the module notes)."""
    if a_max * a_max / (4 * mu_min) * CRITICAL <= b_cap:
        best, a_best, b_best = a_max / 2, a_max, a_max * a_max / (4 * mu_min) * CRITICAL
    else:  # b capped: a just below 2 sqrt(b_cap mu_min), so the pair is complex
        best = math.sqrt(b_cap * mu_min)
        a_best, b_best = 2 * best / CRITICAL, b_cap
    if target is None or target > best:
        return a_best, b_best, best
    if target * target / mu_min * CRITICAL > b_cap:  # the target is the best: take it
        return a_best, b_best, best
    return 2 * target, target * target / mu_min * CRITICAL, best


def _nlp(mus: np.ndarray, a_max: float, b_cap: float, target: float | None) -> Any:
    """The NLP in ``(a, b, alpha)``; with a target alpha is fixed and the gain minimised."""
    x = ca.SX.sym("x", 3)
    a, b, alpha = x[0], x[1], x[2]
    g = [a - 2 * alpha]
    for mu in mus:
        _p, q_re, _q_im = shifted_coefficients(a, b, alpha, float(mu.real), float(mu.imag))
        g.append(q_re)
        if mu.imag != 0:
            g.append(rate_gap(a, b, alpha, float(mu.real), float(mu.imag)))
    f = -alpha if target is None else (a / a_max) ** 2 + (b / b_cap) ** 2
    return ca.nlpsol("cpf_coordination_design", "ipopt",
                     {"x": x, "f": f, "g": ca.vertcat(*g)}, IPOPT_OPTIONS)


def _polish(mus: np.ndarray, l11: np.ndarray, a_max: float, b_cap: float,
            seeds: Sequence[tuple[float, float]]) -> list[tuple[float, float]]:
    """The point IPOPT ends at from each seed, maximising alpha, clipped into the box.

    IPOPT's point is kept whatever its status: it may report a failure at the optimum
    itself; the caller re-evaluates every point from the eigenvalues.
    """
    solver = _nlp(mus, a_max, b_cap, None)
    n_g = solver.size_out("g")[0]
    found = []
    for seed in seeds:
        start = [seed[0], seed[1], max(0.0, coordination_rate(l11, *seed)) * START_ALPHA]
        res = solver(x0=start, lbx=[0.0, 0.0, 0.0], ubx=[a_max, b_cap, a_max],
                     lbg=[0.0] * n_g, ubg=[math.inf] * n_g)
        a, b = (float(v) for v in np.asarray(res["x"]).ravel()[:2])
        a, b = min(a, a_max), min(b, b_cap)  # IPOPT may end a rounding beyond a bound
        if math.isfinite(a) and math.isfinite(b) and a > 0 and b > 0:
            found.append((a, b))
    return found


def _peaks(rates: np.ndarray, count: int) -> list[tuple[int, int]]:
    """The indices of ``count`` seeds in a grid, :data:`PEAK_SEPARATION` apart.

    The local maxima (no lower than their 8 neighbours) first, the best first, then
    the best other points; one closer than the separation to a seed already taken is
    skipped (a plateau or a ridge gives one seed, not many).

    Examples
    --------
    >>> _peaks(np.array([[0, 1, 0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 2, 0, 0, 0.5]]), 3)
    [(1, 4), (0, 1), (1, 7)]
    """
    is_peak = rates >= maximum_filter(rates, size=3, mode="nearest")
    flat = np.argsort(-rates, axis=None, kind="stable")
    flat = np.concatenate([flat[is_peak.ravel()[flat]], flat[~is_peak.ravel()[flat]]])
    chosen: list[tuple[int, int]] = []
    for k in flat:
        i, j = (int(v) for v in np.unravel_index(k, rates.shape))
        if all(max(abs(i - p), abs(j - q)) > PEAK_SEPARATION for p, q in chosen):
            chosen.append((i, j))
            if len(chosen) == count:
                break
    return chosen


def design_coordination(graph: Digraph, radii: Sequence[float] | None = None,
                        bounds: CoordinationBounds | None = None,
                        target: float | None = None) -> CoordinationDesign:
    """Choose (a, b) for the fastest coordination, or for ``target`` with the least gain.

    Parameters
    ----------
    graph : Digraph
        Must have a globally reachable vertex (else :class:`DesignError`: no rate exists).
    radii : sequence of float, optional
        ``R_i`` (default 1), for the force limit.
    bounds : CoordinationBounds, optional
    target : float, optional
        alpha > 0 [1/s].

    Returns
    -------
    CoordinationDesign
        ``met`` is False when no gain within the bounds reaches the target;
        ``best_rate`` is then the best there is.

    Examples
    --------
    >>> ring = Digraph.from_edges([[1, 2], [2, 3], [3, 1]])  # L (21)
    >>> d = design_coordination(ring, bounds=CoordinationBounds(4, 10))
    >>> round(d.a, 6), round(d.b, 6), round(d.rate, 6), d.method
    (4.0, 4.0, 1.0, 'nlpsol (IPOPT)')
    >>> chain = Digraph.from_edges([[2, 1], [3, 2]])  # real spectrum: critical damping
    >>> d = design_coordination(chain, target=0.5)
    >>> d.a, round(d.b, 9), round(d.rate, 6), d.defective
    (1.0, 0.25, 0.5, True)
    """
    bounds = CoordinationBounds() if bounds is None else bounds
    check_target(target)
    _check_graph(graph)
    R = [1.0] * graph.n if radii is None else [float(r) for r in radii]
    out_degree = graph.out_degree()
    b_cap, b_limit = bounds.b_cap(R, out_degree)
    if b_cap < GAIN_RANGE[0]:
        raise DesignError(f"--force-max {bounds.force_max:g} caps b at {b_cap:.3g}, below "
                          f"{GAIN_RANGE[0]:g} (limits.GAIN_RANGE): it excludes every admissible b")
    l11 = laplacian_spectrum(graph).l11_eigenvalues
    mus = _distinct(l11)
    aim = None if target is None else target * (1 + TARGET_MARGIN)
    if mus.size == 0:  # one robot: no link, A_cl is -a alone and b does nothing
        best = bounds.a_max
        a = best if aim is None or aim > best else aim
        b = min(1.0, b_cap)
        method = "no link: the rate is a"
        search = OptimumSearch("no link: the rate is a, at most a_max", True, best)
    elif np.all(np.abs(mus.imag) <= REAL_RTOL * np.abs(mus)):
        a, b, best = _closed_form(float(np.min(mus.real)), bounds.a_max, b_cap, target)
        method = "closed form"
        search = OptimumSearch("closed form of a real spectrum (critical damping)", True, best)
    else:
        a, b, best, method, search = _numerical(l11, mus, bounds.a_max, b_cap, aim)
    rate = coordination_rate(l11, a, b)
    eigenvalues = closed_loop_eigenvalues(l11, a, b)
    design = CoordinationDesign(
        a=a, b=b, rate=rate, best_rate=max(best, rate) if target is None else best,
        target=target, method=method, b_cap=b_cap, b_limit=b_limit,
        defective=_defective(mus, a, b, rate), eigenvalues=eigenvalues,
        force=b * max(r * float(d) for r, d in zip(R, out_degree, strict=True)),
        search=search)
    if not rate > 0:  # pragma: no cover - every a, b > 0 in the seed grid's corner converges
        raise DesignError(f"no coordination gains with a positive rate were found within "
                          f"a <= {bounds.a_max:g}, b <= {b_cap:g}")
    return design


def _numerical(l11: np.ndarray, mus: np.ndarray, a_max: float, b_cap: float,
               target: float | None) -> tuple[float, float, float, str, OptimumSearch]:
    # the problem scales as (a, b, alpha) -> (k a, k^2 b, k alpha): the seed grid is spaced in
    # log over many decades below the bounds, and linearly near them
    a_grid = np.union1d(np.geomspace(a_max * 1e-6, a_max, SEED_GRID),
                        np.linspace(0, a_max, SEED_GRID + 1)[1:])
    lowest_b = min(b_cap * 1e-12, a_max * a_max * 1e-4)  # converging b are below ~ a^2
    b_grid = np.union1d(np.geomspace(lowest_b, b_cap, 2 * SEED_GRID),
                        np.linspace(0, b_cap, SEED_GRID + 1)[1:])
    rates = rate_grid(l11, a_grid, b_grid)
    seeds = [(float(a_grid[i]), float(b_grid[j])) for i, j in _peaks(rates, SEED_PEAKS)]
    solved = _polish(mus, l11, a_max, b_cap, seeds)
    found = [*solved, seeds[0]]  # the grid's best stands, should every solve end lower
    found_rates = [coordination_rate(l11, *ab) for ab in found]
    k = int(np.argmax(found_rates))
    (a, b), best = found[k], found_rates[k]
    search = OptimumSearch(
        method="IPOPT on claim C5's conditions", proved=False, best=best, starts=len(seeds),
        reached=sum(r >= best * (1 - AGREE_RTOL) for r in found_rates[:len(solved)]),
        sample=rates.size,
        seeds=f"{len(seeds)} points of a {a_grid.size} x {b_grid.size} grid of (a, b), "
              "log-spaced below the bounds and linear near them (its best local maxima, then "
              f"its best other points, more than {PEAK_SEPARATION} grid steps apart)",
        sample_best=float(np.max(rates)))
    if target is None or best < target:
        return a, b, best, "nlpsol (IPOPT)", search
    a, b = _least_gain(l11, a_max, b_cap, target, (a, b))
    return a, b, best, "least gain over a, on claim C5's interval of b", search


def _least_b(l11: np.ndarray, a: float, b_cap: float, target: float) -> float | None:
    """The least b that meets ``target`` with this a (C5's exact interval), or None."""
    interval = b_interval_for_rate(l11, a, target)
    if interval is None or interval[0] >= b_cap:
        return None
    lo, hi = interval[0], min(interval[1], b_cap)
    return lo + INSIDE * (hi - lo) if math.isfinite(hi) else lo * (1 + INSIDE)


def _least_gain(l11: np.ndarray, a_max: float, b_cap: float, target: float,
                fastest: tuple[float, float]) -> tuple[float, float]:
    """Least ``(a/a_max)^2 + (b/b_cap)^2`` with every eigenvalue left of ``-target``.

    For each a the least b is the lower end of claim C5's exact interval, so this is a
    search in a alone: a grid, then Brent's method about its best point, from the edge
    where the interval opens (found by bisection) when that lies next to it: the least b
    falls steeply beyond the edge, so the optimum may lie just past it, not on it. The
    ``fastest`` gains (which meet the target) stand if no point of the grid does.
    """
    def cost(a: float) -> float:
        b = _least_b(l11, a, b_cap, target)
        return math.inf if b is None else (a / a_max) ** 2 + (b / b_cap) ** 2

    grid = np.linspace(2 * target, a_max, LEAST_GRID + 1)[1:]
    costs = np.array([cost(float(a)) for a in grid])
    k = int(np.argmin(costs))
    if not math.isfinite(costs[k]):
        return fastest
    tries = [float(grid[k])]
    left = float(grid[k - 1]) if k > 0 else 2 * target  # the grid leaves out a = 2 target
    if k > 0 and math.isinf(costs[k - 1]):  # the interval opens between grid[k-1] and grid[k]
        lo, hi = left, float(grid[k])
        for _ in range(100):
            mid = (lo + hi) / 2
            lo, hi = (lo, mid) if math.isfinite(cost(mid)) else (mid, hi)
        left = hi
        tries.append(hi)
    right = float(grid[min(k + 1, grid.size - 1)])
    found = minimize_scalar(cost, bounds=(left, right), method="bounded",
                            options={"xatol": 1e-12})
    tries.append(float(found.x))
    a = min(tries, key=cost)
    b = _least_b(l11, a, b_cap, target)
    return (a, b) if b is not None else fastest


def _defective(mus: np.ndarray, a: float, b: float, rate: float) -> bool:
    """Whether a slowest root of ``lambda^2 + a lambda + b mu`` is double."""
    for mu in mus:
        disc = a * a - 4 * b * mu
        slow = (-a + np.sqrt(disc + 0j).real) / 2
        if abs(slow + rate) <= 1e-9 * max(1.0, rate) and abs(disc) <= 1e-9 * a * a:
            return True
    return False
