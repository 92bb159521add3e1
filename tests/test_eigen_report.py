"""The eigen report: the paper's example against independent reference numbers, formats, plot."""

from __future__ import annotations

import json
import math
import runpy
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings

from cpfkit.coordination import eigen_report
from cpfkit.coordination.analysis import DENSE_CHECK_MAX_VEHICLES, matched_deviation
from cpfkit.errors import CpfkitError
from cpfkit.graph import Digraph, parse_laplacian
from cpfkit.reports.eigen import eigen_report_dict, format_eigen_report
from cpfkit.reports.eigen_plot import b_sweep_values, plot_eigen_report
from tests._strategies import digraphs, gains, relabelled

REFERENCE = Path(__file__).parent / "reference"
REQUIRED_KEYS = {"n", "laplacian", "laplacian_eigenvalues", "globally_reachable", "condition17",
                 "b_max", "a_min", "closed_loop_eigenvalues", "hurwitz", "spectral_abscissa"}


@pytest.fixture(scope="module")
def reference():
    return json.loads((REFERENCE / "eq21_paper_example.json").read_text())


@pytest.fixture(scope="module")
def paper_report():
    L = parse_laplacian("[[1,-1,0],[0,1,-1],[-1,0,1]]")
    return eigen_report(L, Fraction(2), Fraction(1), exact=True, link_failures=True)


def _pairs(values):
    return np.array([complex(re, im) for re, im in values])


def test_reference_file_is_what_the_derivation_script_produces(reference):
    derive = runpy.run_path(str(REFERENCE / "derive_eq21.py"))["derive"]
    assert json.loads(json.dumps(derive())) == reference


def test_the_paper_prose_eigenvalues_are_not_those_of_eq21(reference):
    prose = _pairs(reference["paper_prose_laplacian_eigenvalues"])
    exact = _pairs(reference["laplacian_eigenvalues"])
    assert matched_deviation(prose, exact) > 0.6


def test_paper_example_matches_the_reference(paper_report, reference):
    r, ref = paper_report, reference
    assert r.n == 3
    assert np.asarray(r.graph.laplacian()).tolist() == ref["laplacian"]
    assert matched_deviation(r.laplacian_eigenvalues, _pairs(ref["laplacian_eigenvalues"])) < 1e-14
    assert list(r.globally_reachable) == ref["globally_reachable"]
    c = r.condition17
    assert c.lhs == ref["condition17"]["lhs"]
    assert c.rhs == pytest.approx(ref["condition17"]["rhs"], rel=1e-14)
    assert c.holds is ref["condition17"]["holds"]
    assert c.b_max == pytest.approx(ref["b_max"], rel=1e-14)
    assert c.a_min == pytest.approx(ref["a_min"], rel=1e-14)
    assert matched_deviation(r.closed_loop_eigenvalues,
                             _pairs(ref["closed_loop_eigenvalues"])) < 1e-14
    assert r.hurwitz is ref["hurwitz"]
    assert r.spectral_abscissa == pytest.approx(ref["spectral_abscissa"], abs=1e-14)
    assert r.tightness.tight and float(ref["abscissa_at_b_max_exact"]) == 0
    e = r.exact
    assert [str(x) for x in e.characteristic_polynomial] == ref["closed_loop_charpoly"]
    assert [str(x) for x in e.routh_first_column] == ref["routh_first_column"]
    assert e.hurwitz and e.identities and e.spectrum_identity
    for ours, theirs in zip(r.link_failures.failures, ref["link_failures"], strict=True):
        assert list(ours.edge) == theirs["edge"]
        assert ours.globally_reachable is theirs["globally_reachable"]
        assert ours.rhs == theirs["rhs"] and str(ours.b_max) == theirs["b_max"]
    assert r.link_failures.critical == ()
    assert r.coordinated


def test_radii_do_not_change_the_report(paper_report):
    r = eigen_report(paper_report.graph, 2, 1, radii=[2, 3, 4])
    assert matched_deviation(r.closed_loop_eigenvalues, paper_report.closed_loop_eigenvalues) \
        < 1e-14
    assert r.dense_check.closed_loop_deviation < 1e-12


def test_report_arrays_are_read_only(paper_report):
    with pytest.raises(ValueError, match="read-only"):
        paper_report.closed_loop_eigenvalues[0] = 0


@settings(max_examples=60, deadline=None)
@given(relabelled(digraphs(max_n=7)), gains())
def test_report_is_invariant_under_relabelling(case, ab):
    g, perm = case
    a, b = ab
    r, s = eigen_report(g, a, b), eigen_report(g.relabel(perm), a, b)
    scale = 1.0 + float(np.max(np.abs(r.closed_loop_eigenvalues)))
    # a repeated eigenvalue in a Jordan block is only resolved to ~sqrt(eps) by LAPACK,
    # differently for each vertex order
    assert matched_deviation(r.laplacian_eigenvalues, s.laplacian_eigenvalues) <= 1e-6 * scale
    assert matched_deviation(r.closed_loop_eigenvalues, s.closed_loop_eigenvalues) \
        <= 1e-5 * scale
    assert tuple(sorted(perm[v - 1] for v in r.globally_reachable)) == s.globally_reachable
    assert r.condition17.rhs == pytest.approx(s.condition17.rhs, rel=1e-6, abs=1e-8 * scale)
    if abs(r.condition17.lhs - r.condition17.rhs) > 1e-6 * max(r.condition17.lhs,
                                                               r.condition17.rhs):
        assert r.coordinated == s.coordinated and r.hurwitz == s.hurwitz


@settings(max_examples=60, deadline=None)
@given(digraphs(max_n=6), gains())
def test_json_has_the_keys_and_no_nan(g, ab):
    r = eigen_report(g, *ab, link_failures=True)
    text = format_eigen_report(r, "json")
    data = json.loads(text)  # json.dumps(allow_nan=False) would have raised on NaN
    assert REQUIRED_KEYS <= set(data)
    assert set(data["condition17"]) == {"lhs", "rhs", "holds", "certified", "basis",
                                        "rhs_bounds", "b_max_bounds"}
    assert data["condition17"]["certified"] and data["condition17"]["basis"] == "exact"
    assert len(data["certification"]["radius"]) == data["n"]
    assert len(data["laplacian_eigenvalues"]) == g.n
    assert len(data["closed_loop_eigenvalues"]) == 2 * g.n - 1
    assert "link_failures" in data and "exact_certificate" not in data
    assert "NaN" not in text


def test_json_writes_infinity_as_a_string():
    r = eigen_report(Digraph.from_edges([[2, 1], [3, 1]]), 2, 1)
    data = eigen_report_dict(r)
    assert data["b_max"] == "inf" and data["a_min"] == 0.0 and data["tightness"] is None
    assert data["globally_reachable"] == [1]


@pytest.mark.parametrize("weights", [(1, 1, 1, 1), (1e300, 1e300, 1e300, 1e300),
                                     (1e-300, 1e-300, 1e-300, 1e-300), (1e300, 1e-300, 1, 1),
                                     (1e307, 1e-307, 3, 3), (1e154, 1e154, 1e154, 1)])
@pytest.mark.parametrize(("a", "b"), [(2, 1), (1e200, 1e-200), (1e-200, 1e200),
                                      (1e-300, 1e-300), (1e10, 1e-10)])
def test_extreme_scales_give_no_nan_and_no_warning(weights, a, b):
    # warnings are errors in this suite: an overflow or 0/0 anywhere would fail here
    g = Digraph.from_edges([[1, 2, weights[0]], [2, 3, weights[1]], [3, 1, weights[2]],
                            [1, 3, weights[3]]])
    r = eigen_report(g, a, b, link_failures=True)
    text = format_eigen_report(r, "json")
    format_eigen_report(r)
    format_eigen_report(r, "markdown")
    assert "NaN" not in text
    data = json.loads(text)
    assert data["condition17"]["holds"] == (data["condition17"]["rhs"] == 0.0
                                            or r.condition17.holds)


def test_underflowing_lhs_does_not_flip_condition17():
    r = eigen_report(Digraph.from_edges([[2, 1]]), 1e-300, 1e300)  # a^2/b underflows to 0
    assert r.condition17.lhs == 0.0 and r.condition17.rhs == 0.0 and r.condition17.holds


def _squeeze(text: str) -> list[str]:
    return [" ".join(line.split()) for line in text.splitlines()]


def test_text_table_of_the_paper_example(paper_report):
    lines = _squeeze(format_eigen_report(paper_report))
    for expected in ("globally reachable vertices 1, 2, 3",
                     "(17) rhs max Im(mu)^2/Re(mu), mu != 0 0.5 at mu = 1.5 - 0.866025j",
                     "(17) holds yes (proven exactly)",
                     "b_max (largest b for a = 2) 8",
                     "a_min (smallest a for b = 1) 0.707107",
                     "closed loop A_cl (20) Hurwitz yes",
                     "spectral abscissa max Re(lambda) -0.5 (slowest decay rate 0.5 1/s)",
                     "2 1.5 - 0.866025j 0.5 -1.5 - 0.866025j -0.5 + 0.866025j",
                     "3 1.5 + 0.866025j 0.5 -1.5 + 0.866025j -0.5 - 0.866025j",
                     "Routh first column 1, 6, 35/3, 64/5, 273/32, 6",
                     "exact verdict Hurwitz",
                     "critical links: none"):
        assert expected in lines, expected
    assert lines[-1].startswith("verdict: coordinated")


def test_markdown_has_the_same_rows(paper_report):
    md = format_eigen_report(paper_report, "markdown")
    assert md.startswith("## cpfkit eigen: 3 vehicles")
    assert "| b_max (largest b for a = 2) | 8 |" in md
    assert "### Exact certificate" in md and "### Link failures" in md


def test_unknown_format_is_rejected(paper_report):
    with pytest.raises(CpfkitError, match="format must be text, json or markdown, got 'xml'"):
        format_eigen_report(paper_report, "xml")


@pytest.mark.parametrize(("edges", "a", "b", "verdict"), [
    ("1:2,1:3", 2, 1, "no globally reachable vertex; the 2 sink components {2}, {3} hear no "
                      "one outside themselves"),
    ("1:2,2:3,3:1", 1, 3, "(17) fails, a^2/b = 0.333333 <= 0.5; use b < 2 or a > 1.22474"),
])
def test_failing_verdicts(edges, a, b, verdict):
    from cpfkit.graph import parse_edges

    r = eigen_report(parse_edges(edges), a, b)
    assert not r.coordinated
    assert verdict in format_eigen_report(r)


@pytest.mark.parametrize(("edges", "a", "b", "text"), [
    ("1:2,2:3,3:1", 1, Fraction(11, 5),
     "spectral abscissa max Re(lambda) 0.0225794 (unstable: errors grow like exp(0.0225794 t))"),
    ("1:2,1:3", 2, 1, "spectral abscissa max Re(lambda) 0 (not asymptotically stable: no decay)"),
])
def test_the_abscissa_says_growth_or_no_decay(edges, a, b, text):
    from cpfkit.graph import parse_edges

    assert text in _squeeze(format_eigen_report(eigen_report(parse_edges(edges), a, b)))


def test_exact_certificate_decides_on_the_boundary():
    g = Digraph.from_edges([[1, 2], [2, 3], [3, 1]])
    r = eigen_report(g, Fraction(1), Fraction(2), exact=True)  # a^2/b = 1/2 = rhs exactly
    assert r.exact.hurwitz is False and not r.coordinated


def test_large_leader_follower_hierarchy_skips_dense_matrices():
    rng = np.random.default_rng(3)
    n = 3000
    parents = [int(rng.integers(1, v)) for v in range(2, n + 1)]
    edges = [[v, p] for v, p in zip(range(2, n + 1), parents, strict=True)]
    edges += [[1, 2]]  # 2 -> 1 is the tree edge: a 2-cycle at the top
    g = Digraph.from_edges(np.array(edges))
    r = eigen_report(g, 2, 1)
    assert n > DENSE_CHECK_MAX_VEHICLES and r.dense_check is None
    assert r.globally_reachable == (1, 2)
    assert r.closed_loop_eigenvalues.size == 2 * n - 1
    assert r.coordinated and math.isinf(r.condition17.b_max)
    data = eigen_report_dict(r)
    assert data["laplacian"]["format"] == "coo" and data["laplacian"]["shape"] == [n, n]
    assert len(data["laplacian"]["entries"]) == 2 * g.m
    assert "more rows" in format_eigen_report(r)


# --------------------------------------------------------------------------- plot
def test_plot_artists_hold_the_report_data(paper_report):
    p = plot_eigen_report(paper_report)
    offsets = p.laplacian.get_offsets()
    assert matched_deviation(offsets[:, 0] + 1j * offsets[:, 1],
                             paper_report.laplacian_eigenvalues) < 1e-12
    acl = p.closed_loop.get_offsets()
    assert matched_deviation(acl[:, 0] + 1j * acl[:, 1],
                             paper_report.closed_loop_eigenvalues) < 1e-12
    b, abscissa = p.abscissa.get_xdata(), p.abscissa.get_ydata()
    assert np.all(np.diff(b) > 0)
    assert np.all(abscissa[b < 8 * (1 - 1e-9)] < 0) and np.all(abscissa[b > 8 * (1 + 1e-9)] > 0)
    assert list(p.b_max.get_xdata()) == [pytest.approx(8.0)] * 2
    assert p.current.get_xdata()[0] == 1 and p.current.get_ydata()[0] == pytest.approx(-0.5)
    assert p.sweep.get_xscale() == "log"


def test_plot_without_b_max(tmp_path):
    r = eigen_report(Digraph.from_edges([[2, 1]]), 2, 1)
    p = plot_eigen_report(r, num=20)
    assert p.b_max is None and np.all(p.abscissa.get_ydata() < 0)
    assert 1.0 in b_sweep_values(r, 20)
    p.figure.savefig(tmp_path / "x.png")
    assert (tmp_path / "x.png").stat().st_size > 1000


def test_json_of_a_certificate_with_huge_rationals_stays_exact():
    """Float gains give binary rationals; the Routh column then outgrows Python's digit limit."""
    import json
    import sys
    from fractions import Fraction

    from cpfkit.reports.eigen import format_eigen_report

    g = Digraph.from_edges([[i, i % 20 + 1] for i in range(1, 21)])
    r = eigen_report(g, 1e-3, 10, exact=True)
    column = json.loads(format_eigen_report(r, "json"))["exact_certificate"]["routh_first_column"]
    big = [x for x in column if x.startswith(("0x", "-0x"))]
    assert big, "expected an entry beyond the digit limit"
    limit = sys.get_int_max_str_digits()
    for text, exact in zip(column, r.exact.routh_first_column, strict=True):
        p, _, q = text.partition("/")
        value = (Fraction(int(p, 16), int(q or "0x1", 16)) if "0x" in text else Fraction(text))
        assert value == exact
        assert max(exact.numerator.bit_length(), exact.denominator.bit_length()) > 3.3 * limit \
            or "0x" not in text
