"""Claims of Section III: the coordination law (16)-(18), the closed loop (20) and Lin's lemma.

=====  ==================  ====================================================
id     equation            statement
=====  ==================  ====================================================
C1     (16), (18)          the matrix law (16) equals the decentralized law (18)
C2     (13), (20)          sigma(A_cl) = {-a} + roots of l^2 + a l + b mu, no C
C3     (17)                the production (17) iff both roots of l^2 + a l + b mu are stable
C4     Lin's lemma         globally reachable vertex iff 0 is a simple eigenvalue
C5     (17), (20)          (17) with a margin: every eigenvalue of A_cl left of -alpha
=====  ==================  ====================================================

Each check is a plain function whose ingredients (the law, the closed-loop
builder, the condition, the reachability test) are parameters, so the tests
hand it a mutant and watch it fail.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from typing import Any

import numpy as np
import sympy as sp

import cpfkit.coordination.condition17 as eq17
import cpfkit.coordination.rate as rate_module
from cpfkit.coordination.analysis import matched_deviation
from cpfkit.coordination.closed_loop import (
    closed_loop_eigenvalues,
    closed_loop_matrix,
    closed_loop_matrix_symbolic,
)
from cpfkit.coordination.condition17 import derive_root_condition
from cpfkit.coordination.decomposition import decomposition, exact_decomposition
from cpfkit.graph.digraph import Digraph, laplacian_from_weighted_edges
from cpfkit.graph.reachability import (
    has_globally_reachable_vertex,
    strong_components,
    zero_eigenvalue_multiplicity,
)
from cpfkit.graph.spectrum import laplacian_spectrum
from cpfkit.symbolic.coordination_law import (
    coordination_input_decentralized,
    coordination_input_matrix,
)
from cpfkit.verification.registry import Outcome, VerifyContext, claim

__all__ = [
    "PAPER_LAPLACIAN",
    "check_closed_loop_spectrum",
    "check_law_forms",
    "check_lin_lemma",
    "check_root_condition",
    "random_digraph",
]

#: The Laplacian of eq. (21).
PAPER_LAPLACIAN = ((1, -1, 0), (0, 1, -1), (-1, 0, 1))

#: Sampled graphs of C2 per 10,000 samples of the context (stated in the claim).
C2_GRAPHS_PER_10K = 1000


def random_digraph(rng: np.random.Generator, n: int, integer: bool = False) -> Digraph:
    """A random digraph on n vertices: density uniform in (0, 0.8), random weights."""
    p = rng.uniform(0.0, 0.8)
    mask = rng.random((n, n)) < p
    np.fill_diagonal(mask, False)
    rows, cols = np.nonzero(mask)
    edges = np.column_stack([rows + 1, cols + 1]).astype(np.int64)
    if integer:
        return Digraph.from_edges(edges, n=n, weights=[int(w) for w in
                                                       rng.integers(1, 4, rows.size)])
    return Digraph(n, edges, rng.uniform(0.2, 3.0, rows.size))


# --------------------------------------------------------------------------- C1
def check_law_forms(matrix_law: Callable[..., sp.Matrix] = coordination_input_matrix,
                    decentralized_law: Callable[..., sp.Matrix] =
                    coordination_input_decentralized,
                    seed: int = 0) -> Outcome:
    """C1: (16) equals (18) for every digraph on n <= 3 with symbolic weights, and more.

    Symbolic a, b, R_i, eta_i, xi_i throughout; the weights are symbols
    ``w_ij`` on all 1 + 4 + 64 digraphs with n <= 3, and exact rationals on the
    paper's L (21) and on 20 random digraphs with 4 <= n <= 6.
    """
    a, b = sp.symbols("a b", positive=True)
    checked = 0

    def agree(n: int, edges: list[tuple[int, int]], weights: list[Any], L: sp.Matrix) -> bool:
        R = sp.symbols(f"R1:{n + 1}", positive=True)
        eta = sp.symbols(f"eta1:{n + 1}", real=True)
        xi = sp.symbols(f"xi1:{n + 1}", real=True)
        u16 = matrix_law(L, a, b, R, eta, xi)
        u18 = decentralized_law(n, edges, weights, a, b, R, eta, xi)
        return all(sp.expand(x - y) == 0 for x, y in zip(u16, u18, strict=True))

    for n in (1, 2, 3):
        pairs = [(i, j) for i in range(1, n + 1) for j in range(1, n + 1) if i != j]
        for present in itertools.product((False, True), repeat=len(pairs)):
            edges = [e for e, keep in zip(pairs, present, strict=True) if keep]
            weights = [sp.Symbol(f"w_{i}{j}", positive=True) for i, j in edges]
            if not agree(n, edges, weights, laplacian_from_weighted_edges(n, edges, weights)):
                return Outcome(False, f"(16) != (18) for n = {n}, edges {edges}")
            checked += 1
    rng = np.random.default_rng(seed)
    graphs = [Digraph.from_laplacian([list(r) for r in PAPER_LAPLACIAN])]
    graphs += [random_digraph(rng, int(rng.integers(4, 7)), integer=True) for _ in range(20)]
    for g in graphs:
        weights = [sp.Rational(w.numerator, w.denominator) for w in g.exact_weight_values()]
        if not agree(g.n, g.edge_list(), weights, g.laplacian_exact()):
            return Outcome(False, f"(16) != (18) for {g!r}")
        checked += 1
    return Outcome(True, f"(16) equals (18) built from the simulated per-vehicle law on {checked} "
                         "digraphs (all with n <= 3, symbolic weights; L (21); 20 random)")


@claim("C1", "(16), (18)", "exact",
       "the matrix law u = -A eta - B C^-1 L xi (16) equals the decentralized law "
       "u_i = -a eta_i - b R_i sum_{j in J_i} (xi_i - xi_j) (18) elementwise")
def _check_c1(ctx: VerifyContext) -> Outcome:
    return check_law_forms(seed=ctx.seed)


# --------------------------------------------------------------------------- C2
def _exact_spectrum_identity(graph: Digraph, symbolic_radii: bool,
                             builder: Callable[..., sp.Matrix]) -> tuple[bool, bool]:
    """(charpoly(A_cl) == (l + a) det(l (l + a) I + b L11), charpoly free of R_i)."""
    a, b = sp.symbols("a b", positive=True)
    lam = sp.Symbol("lambda")
    d = exact_decomposition(graph)
    R = None if symbolic_radii else [sp.Rational(k + 2, k + 1) for k in range(graph.n)]
    A = builder(d, a, b, R)
    chi = A.charpoly(lam).as_expr()
    L11 = d.L11.to_Matrix()
    m = L11.shape[0]
    target = (lam + a) * (lam * (lam + a) * sp.eye(m) + b * L11).det(method="berkowitz")
    same = sp.expand(chi - target) == 0
    radii = {s for s in chi.free_symbols if s.name.startswith("R")}
    return same, not radii


def check_closed_loop_spectrum(context: VerifyContext,
                               builder: Callable[..., np.ndarray] = closed_loop_matrix,
                               symbolic_builder: Callable[..., sp.Matrix] =
                               closed_loop_matrix_symbolic) -> Outcome:
    """C2: the spectrum of A_cl (20), exactly and on sampled graphs.

    Exact: the characteristic polynomial of the symbolic ``A_cl(a, b, R_1..R_n)``
    equals ``(lambda + a) det(lambda (lambda + a) I + b L11)`` and contains no
    ``R_i``, on the paper's L (21) and on 4 random integer digraphs (n = 2..4,
    symbolic radii for n <= 3, rational radii for n = 4). Sampled:
    ``samples / 10`` random digraphs (2 <= n <= 8, random a, b, R): the
    eigenvalues of the assembled ``A_cl`` match ``{-a}`` plus the roots from
    ``sigma(L11)`` (numpy on the dense L11 and the SCC-block spectrum), and
    do not change with R.
    """
    rng = np.random.default_rng(context.seed + 2)
    exact_graphs = [Digraph.from_laplacian([list(r) for r in PAPER_LAPLACIAN])]
    exact_graphs += [random_digraph(rng, n, integer=True) for n in (2, 3, 3, 4)]
    for g in exact_graphs:
        same, free = _exact_spectrum_identity(g, g.n <= 3, symbolic_builder)
        if not same:
            return Outcome(False, f"charpoly(A_cl) != (l + a) det(l (l + a) I + b L11) for {g!r}")
        if not free:
            return Outcome(False, f"charpoly(A_cl) depends on R_i for {g!r}")
    count = max(1, context.samples * C2_GRAPHS_PER_10K // 10_000)
    worst = 0.0
    for _ in range(count):
        g = random_digraph(rng, int(rng.integers(2, 9)))
        a, b = rng.uniform(0.2, 4.0), rng.uniform(0.2, 4.0)
        d = decomposition(g)
        R1, R2 = rng.uniform(0.5, 5.0, g.n), rng.uniform(0.5, 5.0, g.n)
        eig1 = np.linalg.eigvals(builder(d, a, b, R1))
        eig2 = np.linalg.eigvals(builder(d, a, b, R2))
        from_dense = closed_loop_eigenvalues(np.linalg.eigvals(d.L11), a, b)
        from_blocks = closed_loop_eigenvalues(laplacian_spectrum(g).l11_eigenvalues, a, b)
        scale = 1.0 + float(np.max(np.abs(eig1)))
        dev = max(matched_deviation(eig1, from_dense), matched_deviation(eig1, from_blocks),
                  matched_deviation(eig1, eig2)) / scale
        worst = max(worst, dev)
        if not dev < 1e-6:
            return Outcome(False, f"sigma(A_cl) differs from the mu-roots by {dev:.2e} (relative) "
                                  f"for {g!r}, a = {a:.3g}, b = {b:.3g}")
    return Outcome(True, f"exact on L (21) and 4 random digraphs (symbolic a, b, R); "
                         f"{count} sampled digraphs agree to {worst:.1e} (relative)")


@claim("C2", "(13), (20)", "exact+sampled",
       "the eigenvalues of A_cl (20) are -a and the roots of lambda^2 + a lambda + b mu for "
       "mu in sigma(L11), independent of C = diag(1/R_i)",
       cost=0.8)
def _check_c2(ctx: VerifyContext) -> Outcome:
    return check_closed_loop_spectrum(ctx)


# --------------------------------------------------------------------------- C3
def check_root_condition(condition: Any = None) -> Outcome:
    """C3: (17) as the code writes it is the stability condition of ``lambda^2 + a lambda + b mu``.

    ``condition`` is the module that writes (17) (default
    :mod:`cpfkit.coordination.condition17`, looked up when the check runs, so
    that a replaced function is what gets proven). Its four functions are
    proven, not retyped: ``root_condition_ratio`` (Im^2/Re), ``condition17_gap``
    (``a^2 - b ratio``), ``b_max_of`` and ``a_min_of``.

    With roots ``-a/2 +- z``, ``z = x + i y``, ``z^2 = a^2/4 - b mu``: both are
    stable iff ``x^2 < a^2/4``. Eliminating y gives a monic quadratic f in
    ``t = x^2`` with ``f(0) = -(b mu_i)^2/4 <= 0``, so ``x^2 < a^2/4`` iff
    ``f(a^2/4) > 0``. The claim holds when

    1. ``f(a^2/4) = k * gap`` with a factor ``k`` that is positive for all
       ``a, b, mu_r > 0`` and real ``mu_i`` (``sp.simplify``, ``sp.factor``,
       then ``is_positive``);
    2. the imaginary-axis crossing ``lambda = i omega`` (``sp.solve``) occurs at
       exactly one ``b``, and that ``b`` is ``b_max_of(a, ratio)``;
    3. ``gap`` vanishes at ``a = a_min_of(b, ratio) >= 0`` (``sp.simplify``,
       ``is_nonnegative``); as ``gap`` is ``a^2`` minus a term free of ``a``,
       it is positive exactly for ``a > a_min``.
    """
    eq = condition if condition is not None else eq17
    d = derive_root_condition()
    a, b, mu_r, mu_i = (d.symbols[k] for k in ("a", "b", "mu_r", "mu_i"))
    t = d.quadratic.gen
    f = d.quadratic
    if f.degree() != 2 or sp.simplify(f.as_expr().subs(t, 0) + (b * mu_i) ** 2 / 4) != 0:
        return Outcome(False, f"unexpected eliminant quadratic {f.as_expr()}")
    ratio = eq.root_condition_ratio(mu_r, mu_i)
    gap = eq.condition17_gap(a, b, ratio)
    factor = sp.factor(sp.simplify(d.at_boundary / gap))
    if factor.is_positive is not True:
        return Outcome(False, f"part 1: f(a^2/4) / condition17_gap = {factor} is not positive: "
                              f"root_condition_ratio = {ratio} is not the root condition")
    b_max = eq.b_max_of(a, ratio)
    if len(d.crossing_b) != 1 or sp.simplify(d.crossing_b[0] - b_max) != 0:
        return Outcome(False, f"part 2: the roots cross Re = 0 at b = {d.crossing_b}, but "
                              f"b_max_of gives {b_max}")
    a_min = eq.a_min_of(b, ratio, sp.sqrt)
    if (sp.simplify(gap.subs(a, a_min)) != 0 or a_min.is_nonnegative is not True
            or sp.expand(gap - a**2).has(a)):
        return Outcome(False, f"part 3: condition17_gap does not vanish at a = a_min_of = {a_min}")
    return Outcome(True, f"root_condition_ratio = {ratio}; f(a^2/4) = {factor} * "
                         f"condition17_gap with {factor} > 0; roots cross Re = 0 only at "
                         f"b = {d.crossing_b[0]} = b_max_of; condition17_gap(a_min_of) = 0")


@claim("C3", "(17)", "exact",
       "for complex mu with Re mu > 0, both roots of lambda^2 + a lambda + b mu have negative "
       "real part iff a^2/b > Im(mu)^2/Re(mu) (17), for the functions that decide (17) in "
       "condition17, b_max, a_min, the eigen report and the certificate")
def _check_c3(ctx: VerifyContext) -> Outcome:
    return check_root_condition()


# --------------------------------------------------------------------------- C4
def check_lin_lemma(context: VerifyContext,
                    reachable: Callable[[Digraph], bool] = has_globally_reachable_vertex,
                    exact_subset: int = 300) -> Outcome:
    """C4: Lin's lemma and its converse on ``samples`` random digraphs (1 <= n <= 8).

    A globally reachable vertex (from the SCCs, scipy) exists exactly when
    ``n - rank(L) = 1`` (numerical rank); more precisely ``n - rank(L)`` equals the
    number of sink components. On the first ``exact_subset`` graphs (integer
    weights) the rank is exact over the rationals and the algebraic
    multiplicity of 0 (trailing zero coefficients of the exact characteristic
    polynomial) is the same number.
    """
    rng = np.random.default_rng(context.seed + 4)
    with_vertex = 0
    for k in range(context.samples):
        exact = k < exact_subset
        g = random_digraph(rng, int(rng.integers(1, 9)), integer=exact)
        has = reachable(g)
        sinks = strong_components(g).sink_count
        multiplicity = zero_eigenvalue_multiplicity(g, exact=exact)
        with_vertex += has
        if has != (multiplicity == 1) or multiplicity != sinks:
            return Outcome(False, f"{g!r}: globally reachable vertex {has}, sink components "
                                  f"{sinks}, n - rank(L) = {multiplicity}")
        if exact:
            coeffs = g.laplacian_exact().charpoly().all_coeffs()
            algebraic = len(coeffs) - 1 - max(i for i, c in enumerate(coeffs) if c != 0)
            if algebraic != multiplicity:
                return Outcome(False, f"{g!r}: algebraic multiplicity of 0 is {algebraic}, "
                                      f"geometric {multiplicity}")
    return Outcome(True, f"{context.samples} digraphs ({with_vertex} with a globally reachable "
                         f"vertex): n - rank(L) = number of sink SCCs; exact rank and "
                         f"charpoly on {min(exact_subset, context.samples)}")


@claim("C4", "Lin's lemma", "exact+sampled",
       "a digraph has a globally reachable vertex exactly when 0 is a simple eigenvalue of L",
       cost=2.3)
def _check_c4(ctx: VerifyContext) -> Outcome:
    return check_lin_lemma(ctx)


# --------------------------------------------------------------------------- C5
def check_rate_condition(rate: Any = None, samples: int = 20_000, seed: int = 5) -> Outcome:
    """C5: the margin form of (17) as :mod:`cpfkit.coordination.rate` writes it.

    ``rate`` is the module under test (default :mod:`cpfkit.coordination.rate`,
    looked up when the check runs). Exactly, in sympy:

    1. ``lambda = z - alpha`` turns ``lambda^2 + a lambda + b mu`` into
       ``z^2 + p z + q`` with the ``(p, Re q, Im q)`` of ``shifted_coefficients``;
    2. ``rate_gap = Re(q) * condition17_gap(p, 1, root_condition_ratio(Re q, Im q))``:
       by C3 (``a -> p``, ``b mu -> q``), for ``p > 0`` and ``Re q > 0`` the roots
       in z are stable, i.e. those in lambda are left of ``-alpha``, iff
       ``rate_gap > 0``; and ``rate_gap > 0`` forces ``Re q > 0``, while
       ``Re q <= 0`` puts a root at ``Re z >= 0`` (``w^2 = p^2/4 - q`` has
       ``Re(w)^2 >= p^2/4``). ``-a < -alpha`` follows from ``p > 0``;
    3. at ``alpha = 0``, ``rate_gap = b Re(mu) condition17_gap(a, b, ratio)``: (17);
    4. ``rate_gap`` vanishes at both ``b_roots`` (complex mu), the ends of the
       interval of ``b_interval_of``, which are ``(0, b_max_of(a, ratio))`` at
       ``alpha = 0``.

    Then, sampled: ``p > 0 and rate_gap > 0`` against the largest real part of the
    numpy roots at random ``(a, b, alpha, mu)``, and ``b_interval_for_rate``
    against the roots at random b, away from the boundary (1e-9).
    """
    r = rate if rate is not None else rate_module
    z, a, b, alpha, mu_r, mu_i = sp.symbols("z a b alpha mu_r mu_i", real=True)
    p, q_r, q_i = r.shifted_coefficients(a, b, alpha, mu_r, mu_i)
    shift = sp.expand((z - alpha) ** 2 + a * (z - alpha) + b * (mu_r + sp.I * mu_i)
                      - (z ** 2 + p * z + q_r + sp.I * q_i))
    if shift != 0:
        return Outcome(False, f"part 1: lambda = z - alpha leaves {shift} beside z^2 + p z + q")
    gap = r.rate_gap(a, b, alpha, mu_r, mu_i)
    via17 = q_r * eq17.condition17_gap(p, 1, eq17.root_condition_ratio(q_r, q_i))
    if sp.simplify(gap - via17) != 0:
        return Outcome(False, f"part 2: rate_gap = {gap} is not Re(q) * condition17_gap(p, 1, "
                              f"Im(q)^2/Re(q)) = {sp.simplify(via17)}")
    at0 = b * mu_r * eq17.condition17_gap(a, b, eq17.root_condition_ratio(mu_r, mu_i))
    if sp.simplify(gap.subs(alpha, 0) - at0) != 0:
        return Outcome(False, f"part 3: at alpha = 0 rate_gap is {gap.subs(alpha, 0)}, not "
                              f"b Re(mu) condition17_gap = {sp.expand(at0)}")
    pa, pal, pmr, pmi = sp.symbols("a alpha mu_r mu_i", positive=True)
    ends = r.b_roots(pa + 2 * pal, pal, pmr, pmi, sp.sqrt)  # a > 2 alpha
    if any(sp.simplify(r.rate_gap(pa + 2 * pal, end, pal, pmr, pmi)) != 0 for end in ends):
        return Outcome(False, f"part 4: rate_gap does not vanish at the roots {ends} of "
                              "b_roots")
    ends0 = r.b_roots(pa, 0, pmr, pmi, sp.sqrt)
    if sp.simplify(ends0[0]) != 0 or sp.simplify(
            ends0[1] - eq17.b_max_of(pa, eq17.root_condition_ratio(pmr, pmi))) != 0:
        return Outcome(False, f"part 4: at alpha = 0 b_roots are {ends0}, not (0, b_max)")
    rng = np.random.default_rng(seed)
    A = rng.uniform(0.1, 5, samples)
    B = rng.uniform(0.05, 10, samples)
    ALPHA = rng.uniform(0, 2, samples)
    MU = rng.uniform(0.05, 3, samples) + 1j * rng.choice([0.0, 1.0], samples) * rng.uniform(
        -3, 3, samples)
    disc = np.sqrt(A.astype(complex) ** 2 / 4 - B * MU)
    top = np.maximum((-A / 2 + disc).real, (-A / 2 - disc).real)
    claimed = (A - 2 * ALPHA > 0) & (r.rate_gap(A, B, ALPHA, MU.real, MU.imag) > 0)
    clear = np.abs(top + ALPHA) > 1e-9
    wrong = int(np.sum(claimed[clear] != (top[clear] < -ALPHA[clear])))
    misses = 0
    for k in range(200):
        mus = MU[k:k + 3]
        interval = r.b_interval_for_rate(np.concatenate([mus, mus.conj()]), A[k], ALPHA[k])
        for bb in rng.uniform(0.01, 12, 20):
            roots = np.concatenate([np.roots([1, A[k], bb * m]) for m in mus])
            worst = max(roots.real.max(), -A[k])
            if abs(worst + ALPHA[k]) < 1e-7:
                continue
            inside = interval is not None and interval[0] < bb < interval[1]
            misses += inside != (worst < -ALPHA[k])
    if wrong or misses:
        return Outcome(False, f"sampled: the margin condition disagrees with the roots at "
                              f"{wrong} of {int(clear.sum())} draws, b_interval_for_rate at "
                              f"{misses} of 4000")
    return Outcome(True, "lambda = z - alpha gives z^2 + (a - 2 alpha) z + (alpha^2 - a alpha + "
                         "b mu); rate_gap = Re(q) condition17_gap(p, 1, Im(q)^2/Re(q)), so by "
                         "C3 every eigenvalue is left of -alpha iff a > 2 alpha and rate_gap > 0;"
                         " at alpha = 0 it is b Re(mu) times the (17) gap; rate_gap vanishes at "
                         "both b_roots, (0, b_max) at alpha = 0; agrees with the "
                         f"roots at {int(clear.sum())} random draws and 4000 (b, spectrum) "
                         "pairs")


@claim("C5", "(17), (20)", "exact+sampled",
       "(17) with a margin alpha > 0: every eigenvalue of A_cl (20), -a and the roots of "
       "lambda^2 + a lambda + b mu, has real part < -alpha iff a > 2 alpha and "
       "(a - 2 alpha)^2 (alpha^2 - a alpha + b Re mu) > (b Im mu)^2 for every mu in "
       "sigma(L11); at alpha = 0 this is (17); and the interval of b that meets a target "
       "alpha", cost=1.0)
def _check_c5(ctx: VerifyContext) -> Outcome:
    return check_rate_condition(seed=ctx.seed)
