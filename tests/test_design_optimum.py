"""The design optima against independent searches, over several boxes.

Path following: the Jacobian of the loop linearised at the path is derived here by hand
from (1)-(4) and Proposition 1 (and checked against cpfkit's, read from CasADi); a
search of its own (uniform random points in the log-scaled box, then a shrinking
Gaussian random search from the best of them, numpy eigenvalues throughout) finds a best
rate, which cpfkit's ``local_rate`` confirms at that point. The design must be within
:data:`PATH_RTOL` of it, or better. Coordination: the rate of A_cl (20) from the roots of
``lambda^2 + a lambda + b mu`` by the quadratic formula, on a spectrum of L from numpy, over
a dense grid, then Nelder-Mead from its best points; the design must be within
:data:`COORDINATION_RTOL` of it, or better.

Before the multistart designs, the path-following design reached 2.374 1/s with eps0
free in [0.1, 0.5] (the search here: 2.444; the design now 2.457) and 2.987 on the fleet
:data:`OTHER` (here: 3.241; now 3.250), 0.9985 with k <= 4, eps0 in [0.2, 0.6] and torque
<= 6 (here: 1.0018; now 1.0020), and the coordination design 0.3464608 on the graph
:data:`G7` in [0, 1] x [0, 1] (here: 0.3464695), so these tests failed there.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import minimize, minimize_scalar

from cpfkit.coordination.design import CoordinationBounds, design_coordination
from cpfkit.graph.digraph import Digraph
from cpfkit.symbolic.linearisation import linearisation_function, local_rate
from cpfkit.symbolic.path_design import (
    OperatingPoint,
    PathFollowingBounds,
    design_path_following,
)

GAINS = {"k1": 1.0, "k2": 0.8, "k3": 1.0, "k4": 2.0, "eps0": 0.5}
NAMES = ("k1", "k2", "k3", "k4", "eps0")
#: The fleet of Section IV: circles of radii 2, 3, 4 m at v_L = 0.1.
POINTS = tuple(OperatingPoint(0.1 * R, 1 / R, (i,)) for i, R in enumerate((2, 3, 4), start=1))
#: Another fleet: a straight line at 1 m/s and a tight circle (c_c = 2) at -0.5 m/s.
OTHER = (OperatingPoint(1.0, 0.0, (1,)), OperatingPoint(-0.5, 2.0, (2,)))
#: The design may fall this far below the independent search: at the optimum eigenvalues
#: meet (four at once with eps0 free), where they are computed only to about eps^(1/4).
PATH_RTOL = 1e-3
COORDINATION_RTOL = 1e-6


def paper_jacobian(v: float, c_c: float, gains: np.ndarray) -> np.ndarray:
    """J at each row ``(k1, k2, k3, k4, eps0)`` of ``gains``: shape (rows, 4, 4).

    Derived by hand. At the path (x_e = y_e = psi_e = 0, r = phi = c_c v, F = 0) with
    z = (x_e, y_e, psi_e, r - c_c v) and g = sign(v) k2 / eps0: sigma = -g y_e,
    Delta = 1 and s_dot = v + k3 x_e to first order, so (1) gives
    x_e' = -k3 x_e + c v y_e, y_e' = -c v x_e + v psi_e, psi_e' = r~ - c k3 x_e, and
    phi - c v = A x_e + B y_e + C psi_e with A = c k3 + g c v, B = -(k1 g + v),
    C = -(g v + k1). Then N of (3) is phi~' - k4 (r~ - phi~) - (psi_e + g y_e).
    """
    k1, k2, k3, k4, eps0 = (gains[:, i] for i in range(5))
    c = c_c
    g = math.copysign(1.0, v) * k2 / eps0
    A, B, C = c * k3 + g * c * v, -(k1 * g + v), -(g * v + k1)
    zero, one = np.zeros_like(k1), np.ones_like(k1)
    rows = [[-k3, c * v * one, zero, zero],
            [-c * v * one, zero, v * one, zero],
            [-c * k3, zero, zero, one],
            [-A * k3 - B * c * v - C * c * k3 + k4 * A,   # d/dx_e of phi~' + k4 phi~
             A * c * v + k4 * B - g,
             B * v + k4 * C - 1,
             C - k4]]
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)


def fleet_rates(gains: np.ndarray, points, torque_max: float | None) -> np.ndarray:
    """The least -max Re(lambda) over the points per row; -inf where the torque row of J
    exceeds ``torque_max``."""
    worst = np.full(gains.shape[0], np.inf)
    for p in points:
        J = paper_jacobian(p.v, p.c_c, gains)
        rate = -np.max(np.linalg.eigvals(J).real, axis=-1)
        if torque_max is not None:
            rate = np.where(np.max(np.abs(J[:, 3, :]), axis=-1) <= torque_max, rate, -np.inf)
        worst = np.minimum(worst, rate)
    return worst


def independent_search(bounds: PathFollowingBounds, points, seed: int = 2
                       ) -> tuple[float, np.ndarray]:
    """The best rate and its gains: 8192 uniform points in the log-scaled box, then from
    each of the 4 best a random search (128 Gaussian steps a round, shrunk by 0.8 when
    none is better, for 250 rounds or until the steps are 1e-7 of the box)."""
    low = np.log([bounds.k_min] * 4 + [bounds.eps0[0]])
    high = np.log([bounds.k_max, bounds.k2_max, bounds.k_max, bounds.k_max, bounds.eps0[1]])
    span = high - low
    rng = np.random.default_rng(seed)
    u = low + span * rng.random((8192, 5))
    rates = fleet_rates(np.exp(u), points, bounds.torque_max)
    best, best_x = -math.inf, u[0]
    for k in np.argsort(-rates)[:4]:
        x, fx, step = u[k], rates[k], 0.2
        for _ in range(250):
            trial = np.clip(x + step * span * rng.standard_normal((128, 5)), low, high)
            r = fleet_rates(np.exp(trial), points, bounds.torque_max)
            j = int(np.argmax(r))
            if r[j] > fx:
                x, fx = trial[j], r[j]
            else:
                step *= 0.8
                if step < 1e-7:  # 1e-7 of the box's log-width: the search has stalled
                    break
        if fx > best:
            best, best_x = float(fx), x
    return best, np.exp(best_x)


def test_the_jacobian_derived_here_is_cpfkits():
    J = linearisation_function()
    rng = np.random.default_rng(5)
    gains = np.column_stack([rng.uniform(0.1, 5, 20), rng.uniform(0.05, 1, 20),
                             rng.uniform(0.1, 5, 20), rng.uniform(0.1, 5, 20),
                             rng.uniform(0.05, 2, 20)])
    for v, c_c in [(0.2, 0.5), (-0.7, 1.3), (1.0, 0.0), (0.4, -2.0)]:
        mine = paper_jacobian(v, c_c, gains)
        theirs = [np.asarray(J(v=v, c_c=c_c, **dict(zip(NAMES, row, strict=True)))["J"])
                  for row in gains]
        assert np.max(np.abs(mine - np.array(theirs))) <= 1e-12 * np.max(np.abs(mine))


@pytest.mark.slow
@pytest.mark.parametrize("bounds, points", [
    (PathFollowingBounds(eps0=(0.5, 0.5)), POINTS),
    (PathFollowingBounds(eps0=(0.1, 0.5)), POINTS),
    (PathFollowingBounds(k_max=4, eps0=(0.2, 0.6), torque_max=6.0), POINTS),
    (PathFollowingBounds(k_min=0.2, k_max=5, k2_max=0.7, eps0=(0.2, 1.0)), OTHER),
], ids=["eps0 fixed", "eps0 free", "torque limit", "another fleet"])
def test_the_path_following_optimum_is_no_worse_than_an_independent_search(bounds, points):
    best, at = independent_search(bounds, points)
    # the search's best is a rate cpfkit's own eigenvalues give too
    assert min(local_rate(p.v, p.c_c, dict(zip(NAMES, at, strict=True))) for p in points) == \
        pytest.approx(best, rel=1e-9)
    design = design_path_following(points, bounds, GAINS)
    assert design.rate >= best * (1 - PATH_RTOL), (design.rate, best)
    # the design's rate and limits, by the Jacobian derived here
    g = np.array([[design.gains[n] for n in NAMES]])
    assert fleet_rates(g, points, None)[0] == pytest.approx(design.rate, rel=PATH_RTOL)
    if bounds.torque_max is not None:
        assert fleet_rates(g, points, bounds.torque_max * (1 + 1e-9))[0] > 0
    low = [bounds.k_min] * 4 + [bounds.eps0[0]]
    high = [bounds.k_max, bounds.k2_max, bounds.k_max, bounds.k_max, bounds.eps0[1]]
    assert np.all(g[0] >= low) and np.all(g[0] <= high)


def test_a_target_the_box_reaches_is_met():
    bounds = PathFollowingBounds(eps0=(0.1, 0.5))
    design = design_path_following(POINTS, bounds, GAINS, target=2.4)
    assert design.met and design.rate >= 2.4
    assert fleet_rates(np.array([[design.gains[n] for n in NAMES]]), POINTS, None)[0] >= 2.4


# ------------------------------------------------------------------ coordination
RING = Digraph.from_edges([[1, 2], [2, 3], [3, 1]])  # L (21)
_ROWS = [[2, 7], [1, 4, 5, 6, 7], [1], [1, 3], [2, 4, 6, 7], [2, 3, 7], [1, 3, 4, 5]]
#: Seven robots with sigma(L11) = {2, 2.2547 +- 0.7275 j, 4, 4.588, 5.903}: from the best point
#: of the former coarse grid alone IPOPT drifted towards a = b = 0.
G7 = Digraph.from_edges([[i, j] for i, row in enumerate(_ROWS, start=1) for j in row])
WHEEL = Digraph.from_edges([[1, 2], [2, 3], [3, 4], [4, 5], [5, 1], [2, 1], [4, 1]])


def l11_spectrum(graph: Digraph) -> np.ndarray:
    """sigma(L) from numpy's eigenvalues of L = D - A (out-degree), less the one nearest 0."""
    A = np.zeros((graph.n, graph.n))
    for i, j in graph.edges:
        A[i - 1, j - 1] = 1.0
    mu = np.linalg.eigvals(np.diag(A.sum(axis=1)) - A)
    return np.delete(mu, np.argmin(np.abs(mu)))


def rate_at(mus: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """-max Re over -a and both roots of lambda^2 + a lambda + b mu (a, b broadcast)."""
    worst = -a + 0 * b
    for mu in mus:
        root = np.sqrt(a * a - 4 * b * mu + 0j)
        worst = np.maximum(worst, np.maximum((-a + root).real, (-a - root).real) / 2)
    return -worst


def rates_of(mus: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """:func:`rate_at` on the grid a x b."""
    return rate_at(mus, a[:, None], b[None, :])


def coordination_search(mus: np.ndarray, a_max: float, b_max: float) -> float:
    """The best rate: a 600 x 1200 grid (b log-spaced from 1e-6 b_max), then Nelder-Mead on
    the clipped box from its 5 best points."""
    a = np.linspace(a_max / 600, a_max, 600)
    b = np.geomspace(b_max * 1e-6, b_max, 1200)
    grid = rates_of(mus, a, b)

    def minus(x: np.ndarray) -> float:
        ax, bx = min(max(x[0], 1e-12), a_max), min(max(x[1], 1e-15), b_max)
        return -float(rates_of(mus, np.array([ax]), np.array([bx]))[0, 0])

    best = float(np.max(grid))
    for k in np.argsort(-grid, axis=None)[:5]:
        i, j = np.unravel_index(k, grid.shape)
        found = minimize(minus, [a[i], b[j]], method="Nelder-Mead",
                         options={"xatol": 1e-13, "fatol": 1e-15, "maxfev": 4000})
        best = max(best, -float(found.fun))
    return best


@pytest.mark.parametrize("graph, a_max, b_max", [(RING, 4.0, 10.0), (RING, 10.0, 10.0),
                                                 (G7, 1.0, 1.0), (G7, 10.0, 10.0),
                                                 (WHEEL, 3.0, 0.5)],
                         ids=["ring 4x10", "ring 10x10", "G7 1x1", "G7 10x10", "wheel 3x0.5"])
def test_the_coordination_optimum_is_no_worse_than_an_independent_search(graph, a_max, b_max):
    mus = l11_spectrum(graph)
    assert np.any(np.abs(mus.imag) > 1e-6)  # a complex spectrum: IPOPT, not the closed form
    best = coordination_search(mus, a_max, b_max)
    design = design_coordination(graph, bounds=CoordinationBounds(a_max, b_max))
    assert design.rate >= best * (1 - COORDINATION_RTOL), (design.rate, best)
    assert float(rates_of(mus, np.array([design.a]), np.array([design.b]))[0, 0]) == \
        pytest.approx(design.rate, rel=1e-9)
    assert 0 < design.a <= a_max and 0 < design.b <= b_max


#: Six robots whose least gain for a target lies just past the a where the interval of b
#: opens: the former search took that edge itself.
H6 = Digraph.from_edges([[1, 2], [1, 3], [2, 1], [2, 4], [2, 6], [3, 4], [3, 5], [3, 6], [4, 1],
                         [4, 2], [4, 5], [5, 1], [5, 2], [5, 3], [5, 4], [5, 6], [6, 1], [6, 2],
                         [6, 5]])


def least_b(mus: np.ndarray, a: np.ndarray, b_max: float, target: float) -> np.ndarray:
    """The least b <= b_max with rate >= target at each a: a log grid, then bisection below
    its first point that meets the target (inf where none does)."""
    b = np.geomspace(b_max * 1e-9, b_max, 2000)
    ok = rates_of(mus, a, b) >= target
    j = np.argmax(ok, axis=1)
    lo, hi = np.where(j > 0, b[np.maximum(j - 1, 0)], 0.0), b[j]
    for _ in range(60):
        mid = (lo + hi) / 2
        good = rate_at(mus, a, mid) >= target
        lo, hi = np.where(good, lo, mid), np.where(good, mid, hi)
    return np.where(ok.any(axis=1), hi, np.inf)


def least_cost(mus: np.ndarray, a_max: float, b_max: float, target: float) -> float:
    """The least (a/a_max)^2 + (b/b_max)^2 with rate >= target: a grid of 2000 a, then
    Brent's method about its best."""
    def cost(a: np.ndarray) -> np.ndarray:
        return (a / a_max) ** 2 + (least_b(mus, a, b_max, target) / b_max) ** 2

    a = np.linspace(2 * target, a_max, 2001)[1:]
    costs = cost(a)
    k = int(np.argmin(costs))
    left = float(a[k - 1]) if k > 0 else 2 * target
    found = minimize_scalar(lambda x: float(cost(np.array([x]))[0]), method="bounded",
                            bounds=(left, float(a[min(k + 1, a.size - 1)])),
                            options={"xatol": 1e-12})
    return min(float(costs[k]), float(found.fun))


@pytest.mark.parametrize("graph, target", [(H6, 0.5), (H6, 0.8), (G7, 0.3), (RING, 0.5)],
                         ids=["H6 0.5", "H6 0.8", "G7 0.3", "ring 0.5"])
def test_the_least_coordination_gain_is_no_more_than_an_independent_search(graph, target):
    mus = l11_spectrum(graph)
    design = design_coordination(graph, bounds=CoordinationBounds(4.0, 10.0), target=target)
    assert design.met and design.rate >= target
    least = least_cost(mus, 4.0, 10.0, target)
    # the design keeps its rate 1e-5 above the target, which costs about 4e-5 of the gain
    assert (design.a / 4) ** 2 + (design.b / 10) ** 2 <= least * (1 + 1e-4)
