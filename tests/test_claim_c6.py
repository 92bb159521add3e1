"""Claim C6: the simulated coordination loop, linearised at the path, is A_cl (20); its mutants."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import sympy as sp

import cpfkit.coordination.analysis as analysis
import cpfkit.coordination.closed_loop as closed_loop
import cpfkit.symbolic.fleet as fleet_model
from cpfkit.cli.main import main
from cpfkit.coordination.closed_loop import _eq20, _NumPy, _SymPy
from cpfkit.coordination.decomposition import decomposition
from cpfkit.coordination.radii import path_radii
from cpfkit.errors import GraphError
from cpfkit.graph.digraph import Digraph
from cpfkit.graph.reachability import has_globally_reachable_vertex, strong_components
from cpfkit.simulation import backends
from cpfkit.symbolic import robot
from cpfkit.symbolic.control_law import PathFollowingLaw
from cpfkit.symbolic.coordination_law import CoordinationLaw
from cpfkit.symbolic.fleet import FleetData
from cpfkit.symbolic.gains import Gains
from cpfkit.symbolic.path_family import CurveFamily
from cpfkit.symbolic.spline import waypoint_curve
from cpfkit.verification.closed_loop_jacobian import (
    EXACT_INSTANCES,
    check_closed_loop_jacobian,
    coordination_jacobian_function,
    fleet_for,
    path_row,
    reduced_jacobian,
)
from cpfkit.verification.coordination import check_closed_loop_spectrum
from cpfkit.verification.registry import CLAIMS, VerifyContext, report_order
from tests.test_claims import TargetOffset

#: Two random digraphs in the sampled part (and the paper's L (21) before them).
SMALL = VerifyContext(samples=1000)


@pytest.fixture
def fresh_robot_functions():
    """Rebuild the cached per-robot Functions around a test that patches the coordination law."""
    robot._cached_robot_functions.cache_clear()
    yield
    robot._cached_robot_functions.cache_clear()


def test_c6_is_registered_after_c5_and_holds(capsys):
    assert (CLAIMS["C6"].equation, CLAIMS["C6"].method) == ("(16), (20)", "exact+sampled")
    assert report_order().index("C6") == report_order().index("C5") + 1
    assert main(["verify", "--claim", "C6", "--format", "json"]) == 0
    (result,) = json.loads(capsys.readouterr().out)
    assert result["id"] == "C6" and result["equation"] == "(16), (20)" and result["passed"]
    assert "exact on 4 rational fleets" in result["detail"]
    print(result["detail"], f"({result['seconds']} s)")


def test_the_report_builds_A_cl_with_the_builder_that_c6_checks():
    assert analysis.closed_loop_matrix is closed_loop.closed_loop_matrix


def test_the_exact_fleets_have_several_sccs_weights_lines_and_distinct_radii():
    assert all(has_globally_reachable_vertex(i.graph) for i in EXACT_INSTANCES)
    assert max(strong_components(i.graph).count for i in EXACT_INSTANCES) >= 3
    assert any(set(i.graph.exact_weight_values()) - {1} for i in EXACT_INSTANCES)
    assert any(len(set(i.radii)) == i.graph.n for i in EXACT_INSTANCES)
    assert any(set(i.kinds) == {"line"} for i in EXACT_INSTANCES)


def test_the_jacobian_of_the_paper_fleet_is_A_cl_numerically():
    g = Digraph.from_laplacian([[1, -1, 0], [0, 1, -1], [-1, 0, 1]])
    fleet = fleet_for(g, [path_row("ccw", r) for r in (2.0, 3.0, 4.0)], 2.0, 1.0, (0.1, 0.0),
                      PathFollowingLaw(), Gains())
    J = np.asarray(coordination_jacobian_function(fleet)(p=np.zeros(6))["J"])
    d = decomposition(g)
    A = closed_loop.closed_loop_matrix(d, 2.0, 1.0, [2.0, 3.0, 4.0])
    assert np.allclose(reduced_jacobian(J, d.F1, d.F2), A, rtol=0, atol=1e-14)
    assert np.allclose(J[:3, 3:], [[-2, 2, 0], [0, -3, 3], [4, 0, -4]])  # -b C^-1 L, L = (21)
    assert np.allclose(J[3:, :3], np.diag([1 / 2, 1 / 3, 1 / 4]))        # C


# --------------------------------------------------------------------------- A_cl mutants
def _swapped_numeric(d, a, b, radii=None):
    """closed_loop_matrix with C and C^-1 swapped: the same eigenvalues, so C2 cannot see it."""
    R = np.array([float(r) for r in path_radii(radii, d.L.shape[0])])
    return _eq20(float(a), float(b), np.diag(R), np.diag(1 / R), d.F1, d.F2, d.L11, _NumPy)


def _swapped_symbolic(d, a=None, b=None, radii=None):
    n = d.L.shape[0]
    R = ([sp.Symbol(f"R{i}", positive=True) for i in range(1, n + 1)] if radii is None
         else [sp.sympify(r) for r in radii])
    C = sp.diag(*[1 / r for r in R])
    return _eq20(sp.sympify(a), sp.sympify(b), C.inv(), C, d.F1.to_Matrix(), d.F2.to_Matrix(),
                 d.L11.to_Matrix(), _SymPy)


def test_c6_fails_when_closed_loop_matrix_swaps_C_and_its_inverse(monkeypatch):
    assert check_closed_loop_spectrum(VerifyContext(samples=500), builder=_swapped_numeric).passed
    monkeypatch.setattr(closed_loop, "closed_loop_matrix", _swapped_numeric)
    monkeypatch.setattr(analysis, "closed_loop_matrix", _swapped_numeric)
    outcome = check_closed_loop_jacobian(SMALL)
    print(outcome.detail)
    assert not outcome.passed
    assert outcome.detail.startswith("sampled: L (21), R = 2, 3, 4")
    assert "differs from A_cl (20)" in outcome.detail


def test_c6_fails_when_the_exact_A_cl_swaps_C_and_its_inverse(monkeypatch):
    monkeypatch.setattr(closed_loop, "closed_loop_matrix_symbolic", _swapped_symbolic)
    outcome = check_closed_loop_jacobian(SMALL)
    print(outcome.detail)
    assert not outcome.passed and outcome.detail.startswith("exact: L (21): S J S^+")


# --------------------------------------------------------------------------- code mutants
def test_c6_fails_when_the_simulated_coupling_uses_C_for_C_inverse(monkeypatch,
                                                                  fresh_robot_functions):
    def coupling(self, eta, R, laplacian_row, a, b, ops):
        return -a * eta - b / R * laplacian_row  # -B C L xi in place of -B C^-1 L xi (16)

    monkeypatch.setattr(CoordinationLaw, "coordination_input", coupling)
    outcome = check_closed_loop_jacobian(SMALL)
    print(outcome.detail)
    assert not outcome.passed and outcome.detail.startswith("exact: L (21): S J S^+")


def test_c6_fails_when_the_simulated_laplacian_row_has_the_wrong_sign(monkeypatch):
    def wrong_sign(self, xi_i, xi_neighbours, ops):
        return sum((xi_j - xi_i for xi_j in xi_neighbours), 0 * xi_i)

    monkeypatch.setattr(CoordinationLaw, "laplacian_row", wrong_sign)
    outcome = check_closed_loop_jacobian(SMALL)
    assert not outcome.passed and "differs from A_cl (20)" in outcome.detail


def test_the_simulator_integrates_the_fleet_model_that_c6_linearises(monkeypatch):
    monkeypatch.setattr(fleet_model, "casadi_fleet_rate", lambda fleet: ("model", fleet))
    assert backends.casadi_fleet_rate("F") == ("model", "F")


def test_c6_fails_when_the_fleet_rate_couples_the_transposed_graph(monkeypatch):
    original = fleet_model.casadi_fleet_rate

    def transposed(fleet):
        listeners = [[i for i in range(fleet.n) for k in fleet.neighbours[i] if k == j]
                     for j in range(fleet.n)]
        return original(dataclasses.replace(fleet, neighbours=listeners))

    monkeypatch.setattr(fleet_model, "casadi_fleet_rate", transposed)
    outcome = check_closed_loop_jacobian(SMALL)
    assert not outcome.passed and outcome.detail.startswith("exact: L (21): S J S^+")


def test_c6_fails_for_the_law_of_the_context_when_its_target_runs_ahead():
    outcome = check_closed_loop_jacobian(dataclasses.replace(SMALL, law=TargetOffset()))
    assert not outcome.passed and "differs from A_cl (20)" in outcome.detail


def test_c6_fails_when_the_code_sends_s_in_place_of_xi(monkeypatch, fresh_robot_functions):
    monkeypatch.setattr(CoordinationLaw, "path_parameter", lambda self, s, R, ops: s)
    outcome = check_closed_loop_jacobian(SMALL)
    assert not outcome.passed and "the code's (eta, xi) at the path state" in outcome.detail


# --------------------------------------------------------------------------- inputs
def test_fleet_for_runs_integer_weights_as_repeated_links_and_rejects_others():
    law, gains = PathFollowingLaw(), Gains()
    g = Digraph.from_edges([[1, 2], [2, 1]], weights=[3, 1])
    fleet = fleet_for(g, [path_row("line", 1.0)] * 2, 1.0, 1.0, (1.0, 0.0), law, gains)
    assert fleet.neighbours == ((1, 1, 1), (0,))
    with pytest.raises(GraphError, match=r"weight of edge \[1, 2\] must be an integer .* got 3/2"):
        fleet_for(Digraph.from_edges([[1, 2]], weights=[1.5]), [path_row("line", 1.0)] * 2,
                  1.0, 1.0, (1.0, 0.0), law, gains)


def test_path_row_rejects_unknown_kinds_and_lines_with_R_not_1():
    with pytest.raises(ValueError, match="kind must be 'ccw', 'cw' or 'line', got 'spiral'"):
        path_row("spiral", 1.0)
    with pytest.raises(ValueError, match=r"a line has R = ds/dxi = 1, got R = 2.0"):
        path_row("line", 2.0)


def test_the_jacobian_needs_lines_and_circles():
    family = CurveFamily((waypoint_curve([[0, 0], [3, 1], [5, 4]]),))
    fleet = FleetData(paths=[[0, 0, 0, 1, 1]], initial=[[0, 0, 0, 1, 0, 0, 0]],
                      gains=[1, 0.8, 1, 2, 0.5, 2, 1], leader=[0.1, 0], neighbours=[[]], dt=0.01,
                      steps=1, family=family)
    with pytest.raises(ValueError, match=r"lines and circles \(the ARC family\), got 'curve'"):
        coordination_jacobian_function(fleet)
