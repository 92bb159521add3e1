"""Digraph construction, conventions, file formats and every validation branch."""

from __future__ import annotations

import json
from decimal import Decimal
from fractions import Fraction

import networkx as nx
import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings

from cpfkit.errors import CpfkitError, GraphError
from cpfkit.graph.digraph import Digraph
from cpfkit.graph.io import (
    graph_document,
    graph_from_document,
    load_graph,
    parse_edges,
    parse_laplacian,
)
from tests._strategies import digraphs, float_digraphs, relabelled

CYCLE = [[1, 2], [2, 3], [3, 1]]
L21 = [[1, -1, 0], [0, 1, -1], [-1, 0, 1]]


# --------------------------------------------------------------------------- conventions
def test_edge_i_j_means_i_receives_from_j():
    g = Digraph.from_edges([[1, 2]], n=2)
    A = g.adjacency()
    assert A[0, 1] == 1.0 and A[1, 0] == 0.0
    assert g.laplacian().tolist() == [[1.0, -1.0], [0.0, 0.0]]
    assert g.out_degree().tolist() == [1.0, 0.0]


def test_paper_laplacian_from_edges_equals_eq21():
    assert Digraph.from_edges(CYCLE).laplacian().tolist() == L21
    assert Digraph.from_laplacian(L21) == Digraph.from_edges(CYCLE)


def test_weighted_laplacian_and_exact_weights():
    g = Digraph.from_edges([[1, 2, "1/3"], [1, 3, Decimal("0.5")], [3, 2, 2]])
    assert g.exact_weights == (Fraction(1, 3), Fraction(1, 2), Fraction(2))
    L = g.laplacian_exact()
    assert L == sp.Matrix([[sp.Rational(5, 6), -sp.Rational(1, 3), -sp.Rational(1, 2)],
                           [0, 0, 0], [0, -2, 2]])
    assert np.allclose(g.laplacian(), np.array(L.tolist(), dtype=float))


def test_networkx_laplacian_uses_out_degree_in_node_order():
    g = Digraph.from_edges([[1, 2, 2], [2, 3], [3, 1], [1, 3]])
    G = g.to_networkx()
    L_nx = nx.laplacian_matrix(G, nodelist=range(1, 4)).toarray()
    assert np.allclose(L_nx, g.laplacian())
    assert Digraph.from_networkx(G) == g


def test_arrays_are_read_only_and_sorted():
    g = Digraph.from_edges([[3, 1], [1, 2], [2, 3]])
    assert g.edge_list() == [(1, 2), (2, 3), (3, 1)]
    for array in (g.edges, g.weights, g.laplacian(), g.adjacency(), g.out_degree()):
        with pytest.raises(ValueError, match="read-only"):
            array[0] = 7


def test_sparse_and_dense_laplacian_agree():
    g = Digraph.from_edges([[1, 2, 0.5], [2, 1, 3.0], [3, 2, 1.25]])
    assert np.array_equal(g.laplacian(sparse=True).toarray(), g.laplacian())


def test_equality_hash_and_repr():
    a = Digraph.from_edges(CYCLE)
    b = Digraph.from_laplacian(np.array(L21))
    assert a == b and hash(a) == hash(b)
    assert a != Digraph.from_edges([[1, 2], [2, 3]], n=3)
    assert "Digraph(n=3" in repr(a)


def test_isolated_vertices_are_allowed_with_n():
    g = Digraph.from_edges([[1, 2]], n=4)
    assert g.n == 4 and g.m == 1
    assert Digraph(2, [], []).m == 0


def test_relabel_and_without_edge():
    g = Digraph.from_edges([[1, 2], [2, 3]])
    assert g.relabel([3, 2, 1]).edge_list() == [(2, 1), (3, 2)]
    assert g.without_edge(0).edge_list() == [(2, 3)]
    with pytest.raises(GraphError, match=r"permutation must be a permutation of 1\.\.3"):
        g.relabel([1, 1, 2])
    with pytest.raises(GraphError, match=r"edge index must be in 0\.\.1, got 5"):
        g.without_edge(5)


def test_float32_and_integer_numpy_inputs():
    A = np.array([[0, 0.5], [0.25, 0]], dtype=np.float32)
    g = Digraph.from_adjacency(A)
    assert g.weights.tolist() == [0.5, 0.25]
    gi = Digraph.from_laplacian(np.array(L21, dtype=np.int64))
    assert gi.exact_weights == (Fraction(1),) * 3


# --------------------------------------------------------------------------- properties
@settings(max_examples=80, deadline=None)
@given(digraphs())
def test_every_row_of_L_sums_to_zero_exactly(g):
    L = g.laplacian_exact()
    assert all(sum(L.row(i)) == 0 for i in range(g.n))
    assert np.all(g.laplacian().sum(axis=1) == 0.0)  # integer weights: exact in float


@settings(max_examples=80, deadline=None)
@given(float_digraphs())
def test_every_row_of_L_sums_to_zero_float_weights(g):
    L = g.laplacian()
    assert np.all(np.abs(L.sum(axis=1)) <= 1e-13 * np.abs(L).sum(axis=1) + 0.0)
    off = L - np.diag(np.diag(L))
    assert np.all(off <= 0)


@settings(max_examples=60, deadline=None)
@given(relabelled(digraphs()))
def test_relabelling_permutes_the_laplacian(case):
    g, perm = case
    h = g.relabel(perm)
    P = np.zeros((g.n, g.n))
    P[np.array(perm) - 1, np.arange(g.n)] = 1.0  # P e_v = e_perm(v)
    assert np.array_equal(h.laplacian(), P @ g.laplacian() @ P.T)


@settings(max_examples=60, deadline=None)
@given(digraphs())
def test_round_trips_through_every_format(g):
    assert Digraph.from_laplacian(g.laplacian_exact()) == g
    assert Digraph.from_adjacency(np.array(g.adjacency())) == g
    assert Digraph.from_networkx(g.to_networkx()) == g
    assert graph_from_document(json.loads(json.dumps(graph_document(g)))) == g


# --------------------------------------------------------------------------- validation
@pytest.mark.parametrize(("build", "message"), [
    (lambda: Digraph.from_laplacian([[1, -1, 0], [0, 1, -1]]), r"square matrix: 2 rows but row 1"),
    (lambda: Digraph.from_laplacian(np.zeros((2, 3))),
     r"must be a square matrix, got shape \(2, 3\)"),
    (lambda: Digraph.from_adjacency([[0, float("nan")], [0, 0]]),
     r"graph.adjacency entry \(1, 2\) must be finite, got nan"),
    (lambda: Digraph.from_laplacian(np.array([[np.inf, -1], [0, 0]])),
     r"graph.laplacian entry \(1, 1\) must be finite, got inf"),
    (lambda: Digraph.from_laplacian([[1, -1], [0, 0.5]]),
     r"graph.laplacian row 2 must sum to 0 \(L = D - A\), got 0.5"),
    (lambda: Digraph.from_laplacian(np.array([[1.0, -1.0], [0.0, 1e-9]])),
     r"row 2 must sum to 0 \(L = D - A\), got 1e-09"),
    (lambda: Digraph.from_laplacian([[-1, 1], [0, 0]]),
     r"graph.laplacian entry \(1, 2\) must be <= 0 \(minus the weight of edge \[1, 2\]\), got 1"),
    (lambda: Digraph.from_adjacency([[0, -2], [0, 0]]),
     r"entry \(1, 2\) must be >= 0 \(negative weights are rejected\), got -2"),
    (lambda: Digraph.from_edges([[1, 2, -1]]),
     r"graph.edges\[0\] weight of edge \[1, 2\] must be > 0 \(negative weights"),
    (lambda: Digraph.from_edges([[1, 2]], weights=[0]), r"must be > 0 .*got 0"),
    (lambda: Digraph.from_edges([[1, 2, 1e308], [1, 3, 1e308]]),
     r"out-degree of vehicle 1 \(the sum of its edge weights\) overflows float64"),
    (lambda: Digraph(2, [[1, 2]], [-1.0]),
     r"graph.weights\[0\] of edge \[1, 2\] must be finite and > 0"),
    (lambda: Digraph.from_edges([[1, 2], [2, 5]], n=4),
     r"graph.edges\[1\] label 5 out of range 1..4, got \[2, 5\]"),
    (lambda: Digraph.from_edges([[0, 1]]), r"graph.edges\[0\] label 0 out of range 1..n"),
    (lambda: Digraph.from_edges([[1, 2], [2, 1], [1, 2]]),
     r"graph.edges\[2\] duplicates graph.edges\[0\]: \[1, 2\]"),
    (lambda: Digraph.from_edges([]), r"graph.edges is empty and n is not given: empty graph"),
    (lambda: Digraph(0, [], []), r"at least one vehicle \(empty graph\), got n = 0"),
    (lambda: Digraph.from_laplacian([]), r"graph.laplacian is 0 x 0: empty graph"),
    (lambda: Digraph.from_adjacency(np.zeros((0, 0))), r"0 x 0: empty graph"),
    (lambda: Digraph.from_edges([[2, 2]]), r"graph.edges\[0\] is a self-loop \[2, 2\]: rejected"),
    (lambda: Digraph.from_adjacency([[1, 0], [0, 0]]),
     r"graph.adjacency entry \(1, 1\) is a self-loop, got 1: rejected"),
    (lambda: Digraph.from_edges([[1.5, 2]]), r"graph.edges\[0\] labels must be integers, got 1.5"),
    (lambda: Digraph.from_edges([[True, 2]]), r"labels must be integers, got True"),
    (lambda: Digraph.from_edges([[1, 2, 3, 4]]), r"must be a pair \[i, j\] or a triple"),
    (lambda: Digraph.from_edges([[1, 2, 1]], weights=[1]), r"weights given twice"),
    (lambda: Digraph.from_edges([[1, 2]], weights=[1, 2]), r"one entry per edge \(1\), got 2"),
    (lambda: Digraph.from_laplacian([["x", 0], [0, 0]]),
     r"entry \(1, 1\) must be a finite real number, got 'x'"),
    (lambda: Digraph.from_laplacian("[[1]]"), r"must be a square matrix \(list of rows\)"),
    (lambda: Digraph.from_laplacian([[10**400, 0], [0, 0]]), r"must be finite in float64"),
    (lambda: Digraph(2.0, [], []), r"graph.n must be an integer, got 2.0"),
    (lambda: Digraph(2, np.array([[1.0, 2.0]]), [1.0]), r"must be integer pairs of shape \(m, 2\)"),
    (lambda: Digraph(2, [[1, 2]], [1.0], (Fraction(-1),)), r"one positive Fraction per edge"),
])
def test_invalid_graphs_are_rejected_with_a_clear_message(build, message):
    with pytest.raises(GraphError, match=message):
        build()


def test_graph_error_is_a_value_error_and_cpfkit_error():
    with pytest.raises(ValueError, match="self-loop"):
        Digraph.from_edges([[1, 1]])
    assert issubclass(GraphError, CpfkitError)


@pytest.mark.parametrize(("graph", "message"), [
    (nx.Graph([(1, 2)]), r"must be a networkx DiGraph .*got Graph; use G.to_directed\(\)"),
    (nx.MultiDiGraph([(1, 2)]), r"must be a networkx DiGraph"),
    (nx.DiGraph(), r"has no nodes: empty graph"),
    (nx.DiGraph([(0, 1)]), r"nodes must be the vehicle labels 1..2, got \[0, 1\]"),
    (nx.DiGraph([("a", "b")]), r"nodes must be the vehicle labels 1..2"),
    (nx.DiGraph([(1, 1), (1, 2)]), r"self-loop \[1, 1\]"),
    (nx.DiGraph([(1, 2, {"weight": -3})]), r"must be > 0 \(negative weights are rejected\)"),
])
def test_invalid_networkx_graphs(graph, message):
    with pytest.raises(GraphError, match=message):
        Digraph.from_networkx(graph)


# --------------------------------------------------------------------------- CLI strings
def test_parse_edges_and_weights():
    assert parse_edges(" 1:2 , 2:3,3:1 ") == Digraph.from_edges(CYCLE)
    g = parse_edges("1:2:0.5,2:1:1/3,2:3")
    assert g.exact_weights == (Fraction(1, 2), Fraction(1, 3), Fraction(1))


@pytest.mark.parametrize(("text", "message"), [
    ("1:2,2:x", r"--edges item 2 '2:x': vehicle labels must be integers >= 1, got 'x'"),
    ("1:2,-1:2", r"item 2 '-1:2': vehicle labels must be integers >= 1, got '-1'"),
    ("1-2", r"--edges item 1 '1-2': expected i:j or i:j:w"),
    ("1:2,,2:3", r"--edges item 2 is empty"),
    ("1:2:abc", r"weight must be a finite real number, got 'abc'"),
    ("1:2:-1", r"must be > 0 \(negative weights are rejected\)"),
    ("", r"--edges is empty: empty graph"),
    ("1:1", r"--edges: graph.edges\[0\] is a self-loop"),
    ("1:2,1:2", r"--edges: graph.edges\[1\] duplicates graph.edges\[0\]"),
    ("0:1", r"label 0 out of range"),
])
def test_bad_edge_strings(text, message):
    with pytest.raises(GraphError, match=message):
        parse_edges(text)


@pytest.mark.parametrize(("text", "message"), [
    ("[[1,-1],[0,", r"--laplacian is not a JSON matrix such as"),
    ("[[NaN, 0], [0, 0]]", r"--laplacian: non-finite number NaN is not allowed"),
    ("[[1, -1], [0, 0.1]]", r"row 2 must sum to 0 \(L = D - A\), got 1/10"),
    ("[[1, -1, 0], [0, 1, -1]]", r"must be a square matrix"),
    ("{\"a\": 1}", r"must be a square matrix \(list of rows\)"),
])
def test_bad_laplacian_strings(text, message):
    with pytest.raises(GraphError, match=message):
        parse_laplacian(text)


def test_laplacian_string_keeps_decimals_exact():
    g = parse_laplacian("[[0.3, -0.1, -0.2], [0, 0, 0], [0, 0, 0]]")
    assert g.exact_weights == (Fraction(1, 10), Fraction(1, 5))


# --------------------------------------------------------------------------- files
def test_json_and_toml_files(tmp_path):
    j = tmp_path / "g.json"
    j.write_text(json.dumps({"n": 4, "edges": [[1, 2], [2, 3, 0.5]], "description": "x"}))
    t = tmp_path / "g.toml"
    t.write_text('n = 4\nedges = [[1, 2], [2, 3, 0.5]]\n')
    a = tmp_path / "a.toml"
    a.write_text("adjacency = [[0, 1], [0, 0]]\n")
    lap = tmp_path / "l.json"
    lap.write_text(json.dumps({"laplacian": L21}))
    assert load_graph(j) == load_graph(t) == Digraph.from_edges([[1, 2], [2, 3, "1/2"]], n=4)
    assert load_graph(t).exact_weights[1] == Fraction(1, 2)
    assert load_graph(a).edge_list() == [(1, 2)]
    assert load_graph(lap) == Digraph.from_edges(CYCLE)


@pytest.mark.parametrize(("name", "content", "message"), [
    ("g.json", '{"edges": [[1, 2]], "laplacian": [[0]]}',
     r"exactly one of 'edges', 'adjacency', 'laplacian', got \['edges', 'laplacian'\]"),
    ("g.json", '{"n": 2}', r"exactly one of .* got \[\]"),
    ("g.json", '{"edges": [[1, 2]], "weight": 1}', r"unknown keys \['weight'\]"),
    ("g.json", '[[1, 2]]', r"must be an object/table"),
    ("g.json", '{"n": 3, "laplacian": [[0]]}', r"graph.n is only allowed with 'edges'"),
    ("g.json", '{"n": "3", "edges": [[1, 2]]}', r"graph.n must be an integer"),
    ("g.json", '{"edges": "1:2"}', r"graph.edges must be a list"),
    ("g.json", '{"edges": [[1, 2]], "description": 5}', r"description must be a string"),
    ("g.json", '{"edges": [[1, 2.0]]}', r"labels must be integers, got 2.0$"),
    ("g.json", '{"edges": [[1, 2, NaN]]}', r"non-finite number NaN is not allowed"),
    ("g.json", '{"edges": [[1, 2]', r"is not valid JSON"),
    ("g.toml", 'edges = [[1, 2]\n', r"is not valid TOML"),
    ("g.toml", 'edges = [[1, 2, inf]]\n', r"weight must be finite"),
    ("g.toml", 'edges = [[1, 3]]\nn = 2\n', r"label 3 out of range 1..2"),
    ("g.yaml", 'edges: []', r"must end in .json or .toml, got '.yaml'"),
])
def test_bad_graph_files(tmp_path, name, content, message):
    path = tmp_path / name
    path.write_text(content)
    with pytest.raises(GraphError, match=message):
        load_graph(path)


def test_missing_and_unreadable_graph_files(tmp_path):
    with pytest.raises(GraphError, match=r"does not exist"):
        load_graph(tmp_path / "none.json")
    bad = tmp_path / "bin.json"
    bad.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(GraphError, match=r"cannot be read"):
        load_graph(bad)


def test_networkx_is_optional_with_a_clear_message(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "networkx", None)
    g = Digraph.from_edges([[1, 2], [2, 1]])
    with pytest.raises(ImportError, match=r"pip install 'cpfkit\[networkx\]'"):
        g.to_networkx()
