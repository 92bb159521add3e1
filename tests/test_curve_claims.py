"""Claims on general paths: P1 and K1 cover q(tau), B1 checks the spline geometry; each can fail."""

import dataclasses

import casadi as ca
import numpy as np
import pytest
import sympy as sp

from cpfkit.symbolic.backend import CASADI
from cpfkit.symbolic.curve import GEOMETRY_NAMES, JET_NAMES, CurvePath, curve_geometry
from cpfkit.symbolic.spline import SplineCurve
from cpfkit.verification import curves
from cpfkit.verification.exact import residual
from cpfkit.verification.registry import CLAIMS, run_claims

#: Fewer samples for the mutants of B1 (the claim itself uses curves.B1_SAMPLES).
FEW = 200


@pytest.fixture(scope="module")
def results():
    return {r.id: r for r in run_claims(["P1", "K1", "B1"], jobs=1)}


@pytest.mark.parametrize("cid", ["P1", "K1", "B1"])
def test_claim_holds_and_covers_general_paths(results, cid):
    r = results[cid]
    assert r.passed, r.detail
    assert "q(tau)" in CLAIMS[cid].statement or cid == "B1"
    if cid != "B1":
        assert "general q(tau)" in r.detail


def test_b1_is_registered_after_section_ii_and_reports_its_errors(results):
    from cpfkit.verification.registry import report_order

    ids = report_order()
    assert ids.index("N1") < ids.index("B1") < ids.index("C1")
    c = CLAIMS["B1"]
    assert (c.equation, c.method) == ("Sec. II", "sampled")
    detail = results["B1"].detail
    assert "max rel error c_c" in detail and "dc_c/ds" in detail and "closed x2.5" in detail


# --------------------------------------------------------------------------- P1 / K1 mutants
def _curvature_over_speed_squared(first, second, third, ops):
    """c_c = (x'y'' - y'x'')/|q'|^2: right only where |q'| = 1."""
    psi_T, c_c, dc_ds, speed = curve_geometry(first, second, third, ops)
    return psi_T, c_c * speed, dc_ds, speed


def _dc_ds_per_tau(first, second, third, ops):
    """dc_ds = dc_c/dtau: the chain factor 1/|q'| dropped."""
    psi_T, c_c, dc_ds, speed = curve_geometry(first, second, third, ops)
    return psi_T, c_c, dc_ds * speed, speed


def _rendering(geometry):
    jet = ca.SX.sym("jet", len(JET_NAMES))
    parts = ca.vertsplit(jet)
    out = geometry(parts[2:4], parts[4:6], parts[6:8], CASADI)
    return ca.Function("mutant_geometry", [jet], list(out), ["jet"], list(GEOMETRY_NAMES))


def test_curvature_over_speed_squared_fails_the_frame_and_eq1():
    frame = curves.curve_frame_outcome(_curvature_over_speed_squared)
    assert not frame.passed and "d psi_T/ds" in frame.detail
    kinematics = curves.curve_kinematics_outcome(_curvature_over_speed_squared)
    assert not kinematics.passed and "eq. (1)" in kinematics.detail


def test_dc_ds_without_the_chain_factor_fails_the_frame():
    out = curves.curve_frame_outcome(_dc_ds_per_tau)
    assert not out.passed and "dc_c/ds" in out.detail
    # eq. (1) does not involve dc_c/ds: K1 is not the claim that catches this one.
    assert curves.curve_kinematics_outcome(_dc_ds_per_tau).passed


def test_a_casadi_rendering_that_drifts_fails_the_frame():
    """The sympy geometry is right; the evaluated CasADi graph has c_c (1 + 2^-40)."""

    def drifting(first, second, third, ops):
        psi_T, c_c, dc_ds, speed = curve_geometry(first, second, third, ops)
        return psi_T, c_c * (1 + 2.0**-40), dc_ds, speed

    out = curves.curve_frame_outcome(rendering=_rendering(drifting))
    assert not out.passed and "CasADi c_c" in out.detail
    assert curves.curve_frame_outcome(rendering=_rendering(curve_geometry)).passed


def test_a_frame_with_a_swapped_tangent_fails_eq1():
    def swapped(first, second, third, ops):
        (dx, dy), rest = first, curve_geometry(first, second, third, ops)
        return (ops.atan2(dx, dy), *rest[1:])

    assert not curves.curve_frame_outcome(swapped).passed
    assert not curves.curve_kinematics_outcome(swapped).passed


# --------------------------------------------------------------------------- B1
def test_the_independent_dc_ds_formula_is_the_derivative_of_the_curvature():
    tau = sp.Symbol("tau", real=True)
    X, Y = (sp.Function(n, real=True)(tau) for n in ("X", "Y"))
    x1, y1, x2, y2, x3, y3 = (f.diff(tau, k) for k in (1, 2, 3) for f in (X, Y))
    square = x1**2 + y1**2
    cross = x1 * y2 - y1 * x2
    c_c = cross / square ** sp.Rational(3, 2)
    formula = ((x1 * y3 - y1 * x3) * square - 3 * cross * (x1 * x2 + y1 * y2)) / square**3
    jet = sp.symbols("a b c d e f", real=True)
    to_symbols = dict(zip((x3, y3, x2, y2, x1, y1), jet, strict=True))
    assert residual((sp.diff(c_c, tau) / sp.sqrt(square) - formula).xreplace(to_symbols)) == 0
    assert residual((sp.diff(c_c, tau) - formula).xreplace(to_symbols)) != 0


def _parabola() -> SplineCurve:
    """q(t) = (t, t^2) on [0, 1] as a quintic Bezier curve (control points by blossoming)."""
    points = [(i / 5, i * (i - 1) / 20) for i in range(6)]
    return SplineCurve.from_control_points(points, 5)


def test_the_reference_and_the_code_give_the_closed_forms_of_a_parabola():
    """c_c = 2/(1 + 4t^2)^(3/2), dc_c/ds = -24 t/(1 + 4t^2)^3, scaled by 3: / 3 and / 9."""
    t = np.linspace(0.0, 1.0, 41)
    ref = curves.reference_geometry(_parabola(), t, scale=3.0)
    code = CurvePath(_parabola(), translate=(5.0, -1.0), scale=3.0).geometry(t)
    want = {"c_c": 2 / (1 + 4 * t**2) ** 1.5 / 3, "dc_ds": -24 * t / (1 + 4 * t**2) ** 3 / 9,
            "speed": 3 * np.sqrt(1 + 4 * t**2), "psi_T": np.arctan2(2 * t, 1.0)}
    for name, value in want.items():
        np.testing.assert_allclose(ref[name], value, rtol=1e-13, atol=1e-14, err_msg=name)
        np.testing.assert_allclose(code[name], value, rtol=1e-12, atol=1e-13, err_msg=name)


def test_the_samples_include_the_knots_and_their_neighbours():
    curve = curves.b1_paths()[0][1].curve
    tau = curves._sample_parameters(curve, FEW)
    t0, t1 = curve.domain
    assert tau.min() == t0 and tau.max() == t1
    for knot in curve.breakpoints():
        assert knot in tau
        if t0 < knot < t1:
            assert np.sum(np.abs(tau - knot) <= 2e-6 * (t1 - t0)) == 7


def test_b1_fails_when_the_chain_factor_of_dc_ds_is_dropped():
    def per_tau(path, tau):
        g = dict(path.geometry(tau))
        g["dc_ds"] = g["dc_ds"] * g["speed"]
        return g

    out = curves.spline_geometry_outcome(per_tau, samples=FEW)
    assert not out.passed and "dc_c/ds" in out.detail


def test_b1_fails_when_one_spline_coefficient_moves_by_a_micrometre():
    def perturbed(path, tau):
        curve = path.curve
        coefficients = [list(c) for c in curve.coefficients]
        coefficients[len(coefficients) // 2][1] += 1e-6
        moved = dataclasses.replace(curve, coefficients=tuple(map(tuple, coefficients)))
        return dataclasses.replace(path, curve=moved).geometry(tau)

    out = curves.spline_geometry_outcome(perturbed, samples=FEW)
    assert not out.passed, out.detail


def test_b1_fails_when_the_copy_ignores_its_scale():
    def unscaled(path, tau):
        return CurvePath(path.curve).geometry(tau)

    out = curves.spline_geometry_outcome(unscaled, samples=FEW)
    assert not out.passed and "(closed x2.5)" in out.detail


def test_b1_fails_on_a_value_that_is_not_finite():
    def nan_once(path, tau):
        g = dict(path.geometry(tau))
        g["c_c"] = g["c_c"].copy()
        g["c_c"][0] = np.nan
        return g

    assert not curves.spline_geometry_outcome(nan_once, samples=FEW).passed
