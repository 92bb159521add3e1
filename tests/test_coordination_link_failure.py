"""Single link failures: the local block update against a full recomputation."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings

from cpfkit.coordination.analysis import eigen_report
from cpfkit.coordination.link_failure import link_failures
from cpfkit.graph.digraph import Digraph
from cpfkit.graph.reachability import has_globally_reachable_vertex
from tests._strategies import digraphs, float_digraphs, gains


def _full(g: Digraph, k: int, a: float, b: float):
    h = g.without_edge(k)
    r = eigen_report(h, a, b)
    return has_globally_reachable_vertex(h), r.condition17


@settings(max_examples=60, deadline=None)
@given(digraphs(max_n=7), gains())
def test_local_update_equals_full_recomputation(g, ab):
    a, b = ab
    report = link_failures(g, a, b)
    assert len(report.failures) == g.m
    for k, f in enumerate(report.failures):
        assert f.edge == g.edge_list()[k]
        reachable, cond = _full(g, k, a, b)
        assert f.globally_reachable == reachable
        assert f.rhs == pytest.approx(cond.rhs, rel=1e-7, abs=1e-9)
        if abs(cond.lhs - cond.rhs) > 1e-6 * max(cond.lhs, cond.rhs):
            assert f.holds == cond.holds
        assert (f.edge in report.critical) == (not f.stable)


@settings(max_examples=40, deadline=None)
@given(float_digraphs(max_n=6), gains())
def test_local_update_with_float_weights(g, ab):
    a, b = ab
    for k, f in enumerate(link_failures(g, a, b).failures):
        reachable, cond = _full(g, k, a, b)
        assert f.globally_reachable == reachable
        assert f.rhs == pytest.approx(cond.rhs, rel=1e-6, abs=1e-9)


def test_too_costly_analysis_is_skipped_with_a_reason(monkeypatch):
    import cpfkit.coordination.link_failure as module

    monkeypatch.setattr(module, "LINK_FAILURE_WORK_LIMIT", 50)
    g = Digraph.from_edges([[1, 2], [2, 3], [3, 4], [4, 1], [5, 1]])
    report = module.link_failures(g, 2, 1)
    assert report.failures == () and report.critical == ()
    assert report.skipped.startswith("skipped: one 4 x 4 eigen-decomposition per edge")
    assert "sum of k^3 = 2.6e+02 > 50)" in report.skipped


def test_leader_follower_tree_every_link_is_critical():
    g = Digraph.from_edges([[2, 1], [3, 1], [4, 2], [5, 2]])
    report = link_failures(g, 2, 1)
    assert report.critical == tuple(g.edge_list())
    assert all(not f.globally_reachable and math.isinf(f.b_max) for f in report.failures)


def test_redundant_link_is_not_critical_but_changes_b_max():
    # the cycle 1 -> 2 -> 3 -> 1 plus a chord 1 -> 3
    g = Digraph.from_edges([[1, 2], [2, 3], [3, 1], [1, 3]])
    report = link_failures(g, 2, 1)
    by_edge = {f.edge: f for f in report.failures}
    assert report.critical == ()
    assert by_edge[(1, 3)].rhs == pytest.approx(0.5)  # back to the paper's cycle
    assert by_edge[(1, 3)].b_max == pytest.approx(8)


def test_a_link_whose_loss_breaks_condition17():
    # with gains near the edge of (17), dropping the chord restores the cycle's rhs = 1/2
    g = Digraph.from_edges([[1, 2], [2, 3], [3, 1], [1, 3]])
    base = eigen_report(g, 1, 2.1)
    assert base.condition17.holds and base.condition17.rhs == 0  # all mu real
    report = link_failures(g, 1, 2.1)
    assert (1, 3) in report.critical
    f = dict((x.edge, x) for x in report.failures)[(1, 3)]
    assert f.globally_reachable and not f.holds
