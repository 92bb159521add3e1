"""The eigen report against an exact reference on repeated and defective Laplacian spectra.

Issue 23: a strongly connected block of L with a repeated, defective eigenvalue
is returned by LAPACK as a cluster split by about ``eps^(1/k)`` (k the size of
the Jordan block), so a real defective eigenvalue becomes a complex pair and
condition (17) gets a spurious finite ``b_max``. Every graph of the catalogue
``tests/reference/defective_digraphs.py`` is analysed here twice: by
:func:`cpfkit.coordination.analysis.eigen_report` and by the independent exact
reference ``tests/_exact_eigen_reference.py`` (sympy and rationals, no cpfkit),
for several gain pairs each, including gains within 0.1 % of ``b_max``, integer
gains exactly on the boundary of (17) when its right-hand side is rational, and
the gains ``a = 0.001``, ``b = 1e5`` of the bug report. Every expected value comes
from the reference.

Tolerances: eigenvalues, ``rhs``, ``b_max``, ``a_min`` within a relative
:data:`RTOL` (``max(1, |x|)`` for the eigenvalues); an exactly real eigenvalue
must have an imaginary part of exactly 0.0, an exact zero must be 0.0, and when
every eigenvalue is real ``rhs`` must be exactly 0 and ``b_max`` exactly inf;
the spectral abscissa within ``RTOL (1 + |x|)``; every verdict (``holds``,
``hurwitz``, ``coordinated``, reachability, tightness) must equal the exact one.
"""

from __future__ import annotations

import functools
import math
from collections import Counter
from fractions import Fraction
from typing import Any

import mpmath
import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from cpfkit.coordination.analysis import EigenReport, eigen_report
from cpfkit.graph.digraph import Digraph
from tests import _exact_eigen_reference as ref
from tests.reference.defective_digraphs import CATALOGUE, SEARCH_RUNS, Entry, search

RTOL = 1e-9
#: Relative distance of the near-boundary gains from b_max.
BOUNDARY_STEP = 1e-3
ENTRIES = {e.name: e for e in CATALOGUE}

#: What the catalogue promises: at least this many entries of each kind.
MINIMUM_KINDS = {
    "defective-block": 39, "defective-sink": 25, "defective-nonsink": 14, "jordan-3": 13,
    "defective-complex": 3, "defective-irrational": 2, "coupled-jordan": 5,
    "identical-components": 8, "repeated-complex": 8, "repeated-real": 43, "complex": 22,
    "several-sinks": 6, "undirected-part": 6, "weighted-integer": 4, "weighted-rational": 10,
    "simple-spectrum": 8, "large": 5, "rational-rhs": 15,
}
#: Kinds that say a strongly connected block of L is not diagonalisable.
DEFECTIVE_KINDS = {"defective-block", "defective-sink", "defective-nonsink", "jordan-3",
                   "defective-complex", "defective-irrational"}


# ------------------------------------------------------------------ gains
def _gain_labels(entry: Entry) -> list[str]:
    """The gain cases of an entry (see :func:`_gains`), chosen from its declared kinds."""
    labels = ["paper", "half", "bug-report"]
    if "complex" in entry.kinds:  # then b_max is finite (test_catalogue_entry_is_what_it_says)
        labels += ["below-b-max", "above-b-max"]
    else:
        labels += ["large-b"]
    if "rational-rhs" in entry.kinds:
        labels += ["at-b-max"]
    return labels


@functools.cache
def _gains(name: str, label: str) -> tuple[Any, Any]:
    """The gains of a case: exact rationals, or floats (which stand for their binary value).

    ``below-b-max`` and ``above-b-max`` put b 0.1 % from ``b_max`` (for ``a = 1``);
    ``at-b-max`` puts integer gains exactly on the boundary of (17).
    """
    fixed = {"paper": (Fraction(2), Fraction(1)), "half": (Fraction(1, 2), Fraction(3, 2)),
             "bug-report": (0.001, 1e5), "large-b": (Fraction(1), Fraction(10**6))}
    if label in fixed:
        return fixed[label]
    if label == "at-b-max":  # rhs = p/q: a = p, b = p q is exactly b_max, where (17) fails
        rhs = ref.rational(_spectrum(name).rhs)
        return Fraction(rhs.numerator), Fraction(rhs.numerator * rhs.denominator)
    b_max = ref.condition(_spectrum(name), 1, 1).b_max
    step = -BOUNDARY_STEP if label == "below-b-max" else BOUNDARY_STEP
    return 1.0, float(b_max * (1 + step))


CASES = [pytest.param(e.name, label, id=f"{e.name}-{label}")
         for e in CATALOGUE for label in _gain_labels(e)]
#: The gain cases that also check the link-failure table (it costs one analysis per edge).
LINK_LABELS = {"paper", "bug-report", "above-b-max", "large-b", "at-b-max"}
LINK_CASES = [c for c in CASES if c.values[1] in LINK_LABELS]
GRAPHS = [pytest.param(e.name, id=e.name) for e in CATALOGUE]


# ------------------------------------------------------------------ the two sides
@functools.cache
def _exact_graph(name: str) -> ref.Graph:
    """The entry as the reference's exact graph."""
    entry = ENTRIES[name]
    return ref.Graph.from_edges(entry.edges, n=entry.n)


@functools.cache
def _spectrum(name: str) -> ref.Spectrum:
    """The exact spectrum of the entry (cached)."""
    return ref.spectrum(_exact_graph(name))


def _digraph(name: str) -> Digraph:
    """The entry as cpfkit's Digraph, from the same edge list."""
    entry = ENTRIES[name]
    return Digraph.from_edges(entry.edge_list(), n=entry.n)


@functools.cache
def _report(name: str, label: str) -> EigenReport:
    """cpfkit's eigen report, with the link-failure table for :data:`LINK_LABELS` (cached)."""
    a, b = _gains(name, label)
    return eigen_report(_digraph(name), a, b, link_failures=label in LINK_LABELS)


def _close(got: float, want: Any, rtol: float = RTOL) -> bool:
    """``got`` within a relative ``rtol`` of ``want``; an infinity only equals itself."""
    want = float(want)
    if math.isinf(want) or math.isinf(got):
        return got == want
    return abs(got - want) <= rtol * abs(want)


def _compare_condition(where: str, got: Any, want: ref.Condition, all_real: bool,
                       problems: list[str]) -> None:
    """``rhs``, ``b_max`` and ``holds`` of cpfkit (``got``) against the exact ``want``."""
    if all_real:
        if got.rhs != 0.0:
            problems.append(f"{where}: every eigenvalue is real, rhs = {got.rhs!r} != 0")
        if got.b_max != math.inf:
            problems.append(f"{where}: every eigenvalue is real, b_max = {got.b_max!r} != inf")
    else:
        if not _close(got.rhs, want.rhs_value):
            problems.append(f"{where}: rhs = {got.rhs!r}, exact {mpmath.nstr(want.rhs_value, 17)}")
        if not _close(got.b_max, want.b_max):
            problems.append(f"{where}: b_max = {got.b_max!r}, exact "
                            f"{mpmath.nstr(want.b_max, 17)}")
    if got.holds != want.holds:
        problems.append(f"{where}: (17) holds = {got.holds}, exactly {want.holds} "
                        f"(a^2/b = {float(want.lhs)!r}, rhs = {mpmath.nstr(want.rhs_value, 17)})")


def _fail_on(problems: list[str]) -> None:
    """Fail with every mismatch found, one a line."""
    assert not problems, "\n".join(problems)


# ------------------------------------------------------------------ the catalogue
def test_catalogue_keeps_its_promises():
    """At least 40 graphs of 3 to 12 vehicles, unique names, as many of each kind as promised."""
    assert len(CATALOGUE) >= 40
    assert len(ENTRIES) == len(CATALOGUE), "duplicate names"
    assert all(3 <= e.n <= 12 for e in CATALOGUE)
    assert sum(e.n <= 8 for e in CATALOGUE) >= 40
    assert all(e.description and "\n" not in e.description for e in CATALOGUE)
    counts = Counter(k for e in CATALOGUE for k in e.kinds)
    short = {k: (counts[k], m) for k, m in MINIMUM_KINDS.items() if counts[k] < m}
    assert not short, f"kinds below their promised count (have, promised): {short}"
    defective = [e for e in CATALOGUE if e.kinds & DEFECTIVE_KINDS]
    assert all("defective-block" in e.kinds for e in defective)
    assert {e.found for e in CATALOGUE if e.found is not None} <= set(SEARCH_RUNS)
    assert all("defective-block" in e.kinds for e in CATALOGUE if e.found is not None)


@pytest.mark.parametrize("name", GRAPHS)
def test_catalogue_entry_is_what_it_says(name):
    """The declared kinds are exactly those the reference finds, decided exactly."""
    entry, spec = ENTRIES[name], _spectrum(name)
    assert ref.classify(spec) == entry.kinds
    assert ("complex" in entry.kinds) == (not spec.all_real)
    # the block-by-block characteristic polynomial is that of the whole of L
    assert ref.full_charpoly(_exact_graph(name)) == sorted(spec.factors)


def test_the_paper_entry_is_eq21():
    """The control ``paper-eq21`` has the Laplacian printed in eq. (21) of the paper."""
    L = _exact_graph("paper-eq21").laplacian()
    assert L == [[1, -1, 0], [0, 1, -1], [-1, 0, 1]]
    assert _spectrum("paper-eq21").factors == (((1, -3, 3), 1), ((1, 0), 1))
    assert ref.rational(_spectrum("paper-eq21").rhs) == Fraction(1, 2)


def test_the_search_finds_defective_blocks():
    """A short run of the search behind the catalogue finds blocks that are defective."""
    run = dict(SEARCH_RUNS[1], trials=400)
    found = search(**run)
    assert found
    for finding in found:
        assert all(max(sizes) >= 2 for sizes in finding["defective"].values())


# ------------------------------------------------------------------ spectrum and graph facts
@pytest.mark.parametrize("name", GRAPHS)
def test_laplacian_spectrum(name):
    """The multiset of eigenvalues of L, exact reals and zeros, reachability and sinks."""
    spec, report = _spectrum(name), _report(name, "paper")
    problems: list[str] = []
    exact_L = np.array([[float(x) for x in row] for row in spec.laplacian])
    assert np.array_equal(np.asarray(report.graph.laplacian()), exact_L), "the Laplacians differ"
    got = np.asarray(report.laplacian_eigenvalues, dtype=complex)
    want = np.array([complex(e.value) for e in spec.eigenvalues])
    assert got.shape == want.shape
    cost = np.abs(want[:, None] - got[None, :])
    rows, cols = linear_sum_assignment(cost)
    for r, c in zip(rows, cols, strict=True):
        e, z = spec.eigenvalues[r], got[c]
        if cost[r, c] > RTOL * max(1.0, abs(want[r])):
            problems.append(f"eigenvalue {complex(want[r])!r} reported as {complex(z)!r} "
                            f"(|error| = {cost[r, c]:.1e})")
        if e.real and z.imag != 0.0:
            problems.append(f"the exactly real eigenvalue {float(want[r].real)!r} has imag "
                            f"{float(z.imag)!r}")
        if e.is_zero and z != 0:
            problems.append(f"the exact zero is reported as {complex(z)!r}")
    if int(np.count_nonzero(report.structural_zero)) != spec.zero_multiplicity:
        problems.append(f"{int(np.count_nonzero(report.structural_zero))} structural zeros, "
                        f"exactly {spec.zero_multiplicity}")
    if tuple(report.globally_reachable) != spec.globally_reachable:
        problems.append(f"globally reachable {report.globally_reachable}, exactly "
                        f"{spec.globally_reachable}")
    if tuple(report.sink_sets) != spec.sink_sets or report.sink_components != len(spec.sink_sets):
        problems.append(f"sink sets {report.sink_sets}, exactly {spec.sink_sets}")
    _fail_on(problems)


# ------------------------------------------------------------------ the main table
@pytest.mark.parametrize(("name", "label"), CASES)
def test_main_table(name, label):
    """(17), its margins, the closed-loop verdicts and abscissa, tightness, against exact values."""
    a, b = _gains(name, label)
    spec = _spectrum(name)
    exact = ref.report(_exact_graph(name), a, b)
    want = exact.condition
    report = _report(name, label)
    got = report.condition17
    problems: list[str] = []
    _compare_condition("main", got, want, spec.all_real, problems)
    if not _close(got.lhs, want.lhs):
        problems.append(f"lhs = {got.lhs!r}, exact {float(want.lhs)!r}")
    if spec.all_real:
        if got.a_min != 0.0:
            problems.append(f"every eigenvalue is real, a_min = {got.a_min!r} != 0")
    elif not _close(got.a_min, want.a_min):
        problems.append(f"a_min = {got.a_min!r}, exact {mpmath.nstr(want.a_min, 17)}")
    if report.coordinated != exact.coordinated:
        problems.append(f"coordinated = {report.coordinated}, exactly {exact.coordinated}")
    if report.hurwitz != want.hurwitz:
        problems.append(f"hurwitz = {report.hurwitz}, exactly {want.hurwitz}")
    abscissa = float(want.spectral_abscissa)
    if not abs(report.spectral_abscissa - abscissa) <= RTOL * (1 + abs(abscissa)):
        problems.append(f"spectral abscissa {report.spectral_abscissa!r}, exact "
                        f"{mpmath.nstr(want.spectral_abscissa, 17)}")
    t = report.tightness
    if (t is None) != spec.all_real:
        problems.append(f"tightness is {t!r} but b_max is exactly "
                        f"{'inf' if spec.all_real else 'finite'}")
    elif t is not None:
        below = ref.condition(spec, a, t.b_below)
        above = ref.condition(spec, a, t.b_above)
        tight = below.hurwitz and above.sign < 0
        if t.tight != tight:
            problems.append(f"tight = {t.tight} at b = {t.b_below!r}, {t.b_above!r}; exactly "
                            f"{tight}")
    _fail_on(problems)


# ------------------------------------------------------------------ the link-failure table
@pytest.mark.parametrize(("name", "label"), LINK_CASES)
def test_link_failure_table(name, label):
    """Row by row: the graph without each edge, its reachability, rhs, b_max and verdicts."""
    a, b = _gains(name, label)
    rows = ref.link_failures(_exact_graph(name), a, b)
    table = _report(name, label).link_failures
    assert table is not None and table.skipped == ""
    assert [f.edge for f in table.failures] == [r.edge for r in rows]
    problems: list[str] = []
    for f, r in zip(table.failures, rows, strict=True):
        where = f"without {list(r.edge)}"
        if f.weight != float(r.weight):
            problems.append(f"{where}: weight {f.weight!r}, exactly {r.weight}")
        if f.globally_reachable != r.globally_reachable:
            problems.append(f"{where}: globally reachable {f.globally_reachable}, exactly "
                            f"{r.globally_reachable}")
        _compare_condition(where, f, r.condition, r.all_real, problems)
        if f.stable != r.stable:
            problems.append(f"{where}: stable {f.stable}, exactly {r.stable}")
    _fail_on(problems)
