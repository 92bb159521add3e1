"""Gain design: the coordination optimum against an independent grid, the path-following
optimum against a random search, least gains, actuator limits, what backs an optimum and the
scenario writer (the optima against stronger independent searches over several boxes:
``tests/test_design_optimum.py``)."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
import sympy as sp

from cpfkit.coordination.design import (
    CoordinationBounds,
    coordination_rate,
    design_coordination,
)
from cpfkit.errors import DesignError, ScenarioError
from cpfkit.graph.digraph import Digraph
from cpfkit.graph.spectrum import laplacian_spectrum
from cpfkit.simulation.scenario import load_scenario, parse_scenario_text, scenario_source
from cpfkit.simulation.scenario_file import with_gains
from cpfkit.symbolic.linearisation import linearisation_function, local_rate
from cpfkit.symbolic.path_design import (
    LOCAL_STARTS,
    SAMPLE_POINTS,
    OperatingPoint,
    OptimumSearch,
    PathFollowingBounds,
    characteristic_coefficients,
    design_path_following,
    sample_box,
    sampled_rates,
)

RING = Digraph.from_edges([[1, 2], [2, 3], [3, 1]])  # L (21)
CHAIN = Digraph.from_edges([[2, 1], [3, 2]])
STAR = Digraph.from_edges([[2, 1], [3, 1]])
MU_21 = 1.5 + 0.8660254037844386j  # sigma(L11) of (21), 3/2 +- sqrt(3)/2 i
GAINS = {"k1": 1.0, "k2": 0.8, "k3": 1.0, "k4": 2.0, "eps0": 0.5}
POINTS = tuple(OperatingPoint(0.1 * R, 1 / R, (i,)) for i, R in enumerate((2, 3, 4), start=1))


def grid_rates(mus: list[complex], a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """-max Re over -a and both roots of lambda^2 + a lambda + b mu, by the quadratic formula.

    Written here, apart from cpfkit: the reference of the tests below.
    """
    A = a[:, None]
    worst = -A + 0 * b[None, :]
    for mu in mus:
        root = np.sqrt(A * A - 4 * b[None, :] * mu + 0j)
        worst = np.maximum(worst, np.maximum(((-A + root) / 2).real, ((-A - root) / 2).real))
    return -worst


def grid_optimum(mus: list[complex], a_max: float, b_max: float, step: float = 1e-3
                 ) -> tuple[float, float, float]:
    """The best (rate, a, b) over the grid of ``step`` on (0, a_max] x (0, b_max]."""
    a = np.arange(1, round(a_max / step) + 1) * step
    b = np.arange(1, round(b_max / step) + 1) * step
    best = (-math.inf, 0.0, 0.0)
    for k in range(0, a.size, 200):
        rates = grid_rates(mus, a[k:k + 200], b)
        i, j = np.unravel_index(np.argmax(rates), rates.shape)
        if rates[i, j] > best[0]:
            best = (float(rates[i, j]), float(a[k + i]), float(b[j]))
    return best


# ------------------------------------------------------------------ coordination gains
def test_the_optimum_on_graph_21_matches_a_grid_search_at_1e_3():
    design = design_coordination(RING, bounds=CoordinationBounds(4, 10))
    rate, a, b = grid_optimum([MU_21], 4, 10)
    assert (rate, a, b) == pytest.approx((1.0, 4.0, 4.0), abs=1e-9)
    assert design.method == "nlpsol (IPOPT)"
    assert design.rate >= rate - 1e-9  # no grid point is better
    assert design.a == pytest.approx(a, abs=1e-3) and design.b == pytest.approx(b, abs=1e-3)


def test_the_optimum_on_graph_21_is_exact():
    """At a = 4 the rate 2 - Re sqrt(16 - 4 b mu)/2 is stationary at b = 4, where it is 1."""
    b = sp.Symbol("b", positive=True)
    mu = sp.Rational(3, 2) + sp.sqrt(3) / 2 * sp.I
    w = sp.expand(16 - 4 * b * mu)
    re_sqrt = sp.sqrt((sp.Abs(w) + sp.re(w)) / 2)  # Re of the principal square root
    rate = 2 - re_sqrt / 2
    assert sp.simplify(rate.subs(b, 4)) == 1
    assert sp.simplify(sp.diff(rate, b).subs(b, 4)) == 0
    assert sp.diff(rate, b, 2).subs(b, 4).evalf() < 0


@pytest.mark.parametrize("graph, a_max, b_max", [(CHAIN, 2.0, 10.0), (STAR, 4.0, 1.0),
                                                 (RING, 3.0, 0.5)])
def test_the_optimum_matches_a_grid_on_other_graphs_and_bounds(graph, a_max, b_max):
    mus = list(laplacian_spectrum(graph).l11_eigenvalues)
    design = design_coordination(graph, bounds=CoordinationBounds(a_max, b_max))
    rate, _a, _b = grid_optimum(mus, a_max, b_max, step=2e-3)
    assert rate - 1e-3 <= design.rate
    assert design.rate <= rate + 5e-3  # a grid of 2e-3 misses at most this much


def test_a_real_spectrum_has_the_closed_form_of_critical_damping():
    design = design_coordination(CHAIN, bounds=CoordinationBounds(10, 10), target=0.5)
    assert design.method == "closed form"
    assert (design.a, design.b) == pytest.approx((1.0, 0.25))  # 2 alpha, alpha^2 / mu_min
    assert design.defective and design.met
    assert design.rate == pytest.approx(0.5, rel=1e-12)
    # the fastest: a = a_max and the b of critical damping, a_max^2 / (4 mu_min)
    fastest = design_coordination(STAR, bounds=CoordinationBounds(3, 10))
    assert (fastest.a, fastest.b, fastest.rate) == pytest.approx((3.0, 2.25, 1.5))
    # b capped: a = 2 sqrt(b_cap mu_min), rate sqrt(b_cap mu_min)
    capped = design_coordination(STAR, bounds=CoordinationBounds(10, 0.25))
    assert (capped.a, capped.b, capped.rate) == pytest.approx((1.0, 0.25, 0.5))


@pytest.mark.parametrize("graph", [RING, STAR])
def test_a_target_is_met_with_the_least_gain(graph):
    bounds = CoordinationBounds(4, 10)
    design = design_coordination(graph, bounds=bounds, target=0.5)
    assert design.met and design.rate >= 0.5
    mus = list(laplacian_spectrum(graph).l11_eigenvalues)
    a = np.linspace(0, 4, 801)[1:]
    b = np.linspace(0, 10, 2001)[1:]
    rates = grid_rates(mus, a, b)
    cost = (a[:, None] / 4) ** 2 + (b[None, :] / 10) ** 2
    least = float(np.min(np.where(rates >= 0.5, cost, np.inf)))
    assert (design.a / 4) ** 2 + (design.b / 10) ** 2 <= least + 1e-6


def test_an_unreachable_target_reports_the_best_rate():
    design = design_coordination(RING, bounds=CoordinationBounds(4, 10), target=1.5)
    assert not design.met
    assert design.best_rate == pytest.approx(1.0, abs=1e-9)


def test_the_force_limit_caps_b_by_the_radii_and_out_degrees():
    bounds = CoordinationBounds(10, 10, force_max=2.0)
    design = design_coordination(RING, [2, 3, 4], bounds)
    assert design.b_limit == "force_max"
    assert design.b <= 2.0 / 4 + 1e-12  # max R_i d_i = 4 x 1
    assert design.force <= 2.0 + 1e-9
    assert design.rate == pytest.approx(coordination_rate(
        laplacian_spectrum(RING).l11_eigenvalues, design.a, design.b))


def test_no_globally_reachable_vertex_has_no_rate():
    split = Digraph.from_edges([[1, 2], [2, 1], [3, 4], [4, 3]])
    with pytest.raises(DesignError, match=r"no globally reachable vertex.*no rate exists"):
        design_coordination(split)


@pytest.mark.parametrize("kwargs, fragment", [
    ({"a_max": 0.0}, "--a-max must be finite and > 0"),
    ({"b_max": -1.0}, "--b-max must be finite and > 0"),
    ({"a_max": math.nan}, "--a-max must be finite"),
    ({"force_max": 0.0}, "--force-max must be finite and > 0"),
])
def test_bounds_that_admit_no_gain_are_refused(kwargs, fragment):
    with pytest.raises(DesignError, match=fragment):
        CoordinationBounds(**kwargs)


@pytest.mark.parametrize("target", [0.0, -1.0, math.inf, math.nan])
def test_a_target_must_be_positive_and_finite(target):
    with pytest.raises(DesignError, match="--target-rate must be finite and > 0"):
        design_coordination(RING, target=target)


# ------------------------------------------------------------------ path-following gains
def test_characteristic_coefficients_are_those_of_numpy():
    rng = np.random.default_rng(3)
    import casadi as ca

    for _ in range(5):
        M = rng.normal(size=(4, 4))
        coeffs = [float(c) for c in characteristic_coefficients(ca.SX(ca.DM(M)))]
        assert coeffs == pytest.approx(np.poly(M)[1:], rel=1e-10, abs=1e-12)


def _random_rates(bounds: PathFollowingBounds, count: int, seed: int) -> float:
    """The best least local rate over ``count`` random gains in the box (numpy eigvals)."""
    rng = np.random.default_rng(seed)
    J = linearisation_function()
    best = 0.0
    for _ in range(count):
        g = {"k1": rng.uniform(bounds.k_min, bounds.k_max),
             "k2": rng.uniform(bounds.k_min, bounds.k2_max),
             "k3": rng.uniform(bounds.k_min, bounds.k_max),
             "k4": rng.uniform(bounds.k_min, bounds.k_max),
             "eps0": rng.uniform(*bounds.eps0)}
        if bounds.torque_max is not None:
            torque = max(np.max(np.abs(np.asarray(J(v=p.v, c_c=p.c_c, **g)["J"])[3]))
                         for p in POINTS)
            if torque > bounds.torque_max:
                continue
        best = max(best, min(local_rate(p.v, p.c_c, g) for p in POINTS))
    return best


@pytest.mark.parametrize("bounds", [PathFollowingBounds(eps0=(0.5, 0.5)),
                                    PathFollowingBounds(k_max=4, eps0=(0.2, 0.6),
                                                        torque_max=6.0)])
def test_the_path_following_optimum_beats_a_random_search(bounds):
    design = design_path_following(POINTS, bounds, GAINS)
    assert design.rate == pytest.approx(design.best_rate)
    assert design.rate >= _random_rates(bounds, 1500, seed=7) - 1e-9
    if bounds.torque_max is not None:
        assert design.torque <= bounds.torque_max * (1 + 1e-9)
    g = design.gains
    assert bounds.k_min <= min(g["k1"], g["k2"], g["k3"], g["k4"])
    assert max(g["k1"], g["k3"], g["k4"]) <= bounds.k_max and g["k2"] <= bounds.k2_max
    assert bounds.eps0[0] <= g["eps0"] <= bounds.eps0[1]
    assert design.rate > local_rate(0.2, 0.5, GAINS)  # faster than the scenario's 0.368


def test_a_path_following_target_is_met_with_less_gain_than_the_fastest():
    bounds = PathFollowingBounds(eps0=(0.5, 0.5))
    fastest = design_path_following(POINTS, bounds, GAINS)
    target = design_path_following(POINTS, bounds, GAINS, target=0.5)
    assert target.met and target.rate >= 0.5
    assert target.torque < fastest.torque
    assert not design_path_following(POINTS, bounds, GAINS, target=5.0).met


def test_a_torque_limit_below_any_gain_is_refused():
    with pytest.raises(DesignError, match=r"--torque-max 0\.01 excludes every admissible gain"):
        design_path_following(POINTS, PathFollowingBounds(torque_max=0.01), GAINS)


@pytest.mark.parametrize("kwargs, fragment", [
    ({"k_min": 2.0, "k_max": 1.0}, "--k-min must be <= --k-max"),
    ({"k2_max": 1.5}, r"--k2-max must be in \[1e-06, 1\]"),
    ({"eps0": (0.5, 0.1)}, "--eps0 must be a range LO:HI"),
    ({"k_max": math.inf}, "--k-max must be finite"),
])
def test_path_bounds_that_admit_no_gain_are_refused(kwargs, fragment):
    with pytest.raises(DesignError, match=fragment):
        PathFollowingBounds(**kwargs)


# ------------------------------------------------------------------ the scenario writer
def test_with_gains_changes_only_the_gains():
    text, name = scenario_source()
    new, scenario = with_gains(text, {"a": 4.0, "b": 0.25, "k3": 0.5}, name)
    assert (scenario.coordination.a, scenario.coordination.b, scenario.gains.k3) == (4, 0.25, 0.5)
    old_lines = [line for line in text.splitlines() if not line.startswith(("a =", "b =", "k3"))]
    assert [line for line in new.splitlines()
            if not line.startswith(("a =", "b =", "k3"))] == old_lines  # comments kept


@pytest.mark.parametrize("example", ["figure_eight.toml", "racetrack.toml", "inline5.toml",
                                     "near_starts.toml"])
def test_with_gains_reads_back_on_the_examples(example):
    from pathlib import Path

    path = Path(__file__).parents[1] / "examples" / example
    text = path.read_text("utf-8")
    _new, scenario = with_gains(text, {"k1": 0.25, "a": 1.5}, example)
    assert scenario.gains.k1 == 0.25 and scenario.coordination.a == 1.5
    assert [r.initial for r in scenario.robots] == [r.initial for r in load_scenario(path).robots]


def test_with_gains_adds_a_gains_table_when_there_is_none():
    text, name = scenario_source()
    start = text.index("[gains]")
    end = text.index("[graph]")
    bare = text[:start] + text[end:]
    new, scenario = with_gains(bare, {"a": 3.0}, name)
    assert "[gains]" in new and scenario.coordination.a == 3.0
    assert parse_scenario_text(new).gains == parse_scenario_text(bare).gains


def test_inline_gains_cannot_be_rewritten():
    text, name = scenario_source()
    start = text.index("[gains]")
    end = text.index("[graph]")
    inline = "gains = { a = 2.0 }\n" + text[:start] + text[end:]
    with pytest.raises(ScenarioError, match="not a \\[gains\\] table"):
        with_gains(inline, {"a": 3.0}, name)


def test_a_comment_of_an_earlier_design_is_replaced_not_stacked():
    text, name = scenario_source()
    first, _ = with_gains(text, {"a": 3.0}, name, comment="gains chosen by cpfkit design (x)")
    second, _ = with_gains(first, {"a": 4.0}, name, comment="gains chosen by cpfkit design (y)")
    assert second.count("# gains chosen by cpfkit design") == 1
    assert "# gains chosen by cpfkit design (y)" in second
    assert [line for line in second.splitlines() if line.startswith("#")][:-1] == \
        [line for line in text.splitlines() if line.startswith("#")]


def test_the_seed_grid_finds_optima_far_below_the_bounds():
    # b_max << a_max^2: the optimum b is a^2-scaled, decades below a linear grid's first point
    mus = [MU_21]
    design = design_coordination(RING, bounds=CoordinationBounds(1000, 1e-3))
    # the problem scales: (a, b, alpha) -> (k a, k^2 b, k alpha), so the best rate with b <= bmax
    # is sqrt(bmax) times the best with b <= 1 and a free
    unit = grid_optimum(mus, 4, 1, step=2e-3)[0]
    assert design.rate == pytest.approx(unit * math.sqrt(1e-3), rel=2e-3)
    tiny = design_coordination(RING, bounds=CoordinationBounds(1e-6, 10))
    assert tiny.rate > 0 and tiny.a <= 1e-6


def test_one_robot_has_no_link_and_the_rate_is_a():
    one = Digraph.from_edges([], n=1)
    design = design_coordination(one, bounds=CoordinationBounds(3, 10))
    assert (design.a, design.rate, design.method) == (3, 3, "no link: the rate is a")
    assert design_coordination(one, target=0.5).rate == pytest.approx(0.5, rel=1e-4)


def test_a_wide_box_is_no_worse_than_a_narrow_one():
    narrow = design_path_following(POINTS, PathFollowingBounds(), GAINS)
    wide = design_path_following(POINTS, PathFollowingBounds(k_max=1e4), GAINS)
    assert wide.rate >= narrow.rate * (1 - 1e-6)


@pytest.mark.parametrize("target, fragment", [(1e-300, "must be in [1e-06, 1e+06] 1/s"),
                                              (1e7, "must be in [1e-06, 1e+06] 1/s")])
def test_a_target_outside_the_gain_range_is_refused(target, fragment):
    with pytest.raises(DesignError, match=re.escape(fragment)):
        design_coordination(RING, target=target)


def test_quoted_gain_keys_are_rewritten():
    text, name = scenario_source()
    quoted = text.replace("k1 = 1.0", '"k1" = 1.0')
    new, scenario = with_gains(quoted, {"k1": 0.25}, name)
    assert scenario.gains.k1 == 0.25 and '"k1"' not in new


# ------------------------------------------------------------------ what backs an optimum
def test_the_search_of_the_path_following_optimum_is_recorded():
    design = design_path_following(POINTS, PathFollowingBounds(eps0=(0.1, 0.5)), GAINS)
    search = design.search
    assert not search.proved and search.best == design.best_rate
    assert search.starts == LOCAL_STARTS + 1 and 1 <= search.reached <= search.starts
    assert search.sample == SAMPLE_POINTS
    # the sample's best is what the batch gives, and below the polished best
    rates, _torque = sampled_rates(POINTS, sample_box(PathFollowingBounds(eps0=(0.1, 0.5))))
    assert search.sample_best == pytest.approx(float(np.max(rates)), rel=1e-12)
    assert search.sample_best < design.best_rate
    text = search.statement()
    assert text.startswith(f"best of {LOCAL_STARTS + 1} local solves")
    assert "Not proved" in text and "4096-point Sobol sample" in text
    assert search.as_dict()["statement"] == text


def test_the_batch_of_sampled_rates_is_local_rate():
    bounds = PathFollowingBounds(k_max=4, eps0=(0.2, 0.6))
    gains = sample_box(bounds, 8)
    rates, torque = sampled_rates(POINTS, gains)
    J = linearisation_function()
    for row, rate, worst in zip(gains, rates, torque, strict=True):
        g = dict(zip(("k1", "k2", "k3", "k4", "eps0"), row, strict=True))
        assert rate == pytest.approx(min(local_rate(p.v, p.c_c, g) for p in POINTS), rel=1e-12)
        assert worst == pytest.approx(max(np.max(np.abs(np.asarray(
            J(v=p.v, c_c=p.c_c, **g)["J"])[3])) for p in POINTS), rel=1e-12)
    assert np.all((gains >= [0.1, 0.1, 0.1, 0.1, 0.2]) & (gains <= [4, 1, 4, 4, 0.6]))


@pytest.mark.parametrize("count", [0, 3, 100, 2.0, True])
def test_a_sample_of_the_box_needs_a_power_of_2(count):
    with pytest.raises(DesignError, match=f"power of 2 points, got {re.escape(repr(count))}"):
        sample_box(PathFollowingBounds(), count)


def test_a_closed_form_is_a_proved_optimum():
    design = design_coordination(CHAIN, bounds=CoordinationBounds(10, 10))
    assert design.search.proved and design.search.best == design.best_rate
    assert design.search.statement() == \
        "closed form of a real spectrum (critical damping): the optimum, proved"
    ring = design_coordination(RING, bounds=CoordinationBounds(4, 10))
    assert not ring.search.proved and ring.search.starts == 8 and ring.search.reached >= 1
    assert ring.search.sample_best <= ring.rate
    assert "Not proved" in ring.search.statement()


def test_a_statement_names_a_sample_with_no_admissible_point():
    search = OptimumSearch("IPOPT", False, 1.25, starts=3, reached=2, sample=64,
                           seeds="three points", sample_best=None)
    assert search.statement() == (
        "best of 3 local solves (IPOPT) from three points; 2 of them reached it (within 0.1 %), "
        "and no point of the sample keeps the actuator limit. Not proved: how far the global "
        "optimum may lie above it is not bounded")
    assert search.as_dict()["sample_best"] is None
