"""Numerical edges of the CasADi controller (Proposition 1)."""

import math

import casadi as ca
import mpmath
import numpy as np
import pytest

from cpfkit import Gains
from cpfkit.symbolic.backend import CASADI, SINC_SERIES_RADIUS
from cpfkit.symbolic.control_law import PathFollowingLaw
from cpfkit.symbolic.functions import (
    CONTROLLER_OUTPUTS,
    controller_function,
    evaluate,
    law_function,
)
from cpfkit.symbolic.path import Circle, Line

LAW = PathFollowingLaw()
GAINS = Gains(k2=1.0)  # k2 = 1 is the hardest case for sigma: its asin argument tends to 1


def _law(**state):
    base = dict(x_e=0.3, y_e=0.2, psi_e=0.1, v=1.0, r=0.05, s=1.0, F=0.1, c_c=0.25)
    base.update(state)
    return evaluate(law_function(), **base, **GAINS.as_dict())


def _controller(path, **pose):
    base = dict(x=1.0, y=0.5, psi=0.2, v=1.0, r=0.0, s=0.3, F=0.0)
    base.update(pose)
    x0, y0, h0, kappa = path.arc()
    return evaluate(controller_function(), **base, x0=x0, y0=y0, h0=h0, kappa=kappa,
                    **GAINS.as_dict())


def _all_finite(out):
    return all(np.all(np.isfinite(v)) for v in out.values())


def _sigma(y_e, v, gains=GAINS):
    return float(LAW.sigma(ca.DM(y_e), ca.DM(v), gains, CASADI))


def test_controller_is_finite_at_psi_e_equal_sigma_exactly():
    y_e = 0.7
    sigma = _sigma(y_e, 1.0)
    out = _law(y_e=y_e, psi_e=sigma)
    assert float(out["sigma"]) == sigma
    assert _all_finite(out)
    assert float(out["delta"]) == pytest.approx(math.cos(sigma), abs=1e-15)


@pytest.mark.parametrize("y_e", [0.0, -0.0])
def test_controller_is_finite_at_zero_cross_track_error(y_e):
    out = _law(y_e=y_e)
    assert _all_finite(out) and float(out["sigma"]) == 0.0


def test_controller_is_finite_at_zero_speed():
    out = _law(v=0.0)
    assert _all_finite(out)
    assert float(out["sigma"]) == 0.0  # sign(0) = 0
    assert float(out["s_dot"]) == pytest.approx(GAINS.k3 * 0.3)


@pytest.mark.parametrize("y_e", [1e15, -1e15])
@pytest.mark.parametrize("v", [1.0, -1.0])
def test_controller_is_finite_at_huge_cross_track_error(y_e, v):
    out = _law(y_e=y_e, v=v)
    assert _all_finite(out)
    assert abs(float(out["sigma"])) == pytest.approx(math.pi / 2, abs=1e-7)


@pytest.mark.parametrize("psi_e", [math.pi, -math.pi])
def test_controller_is_finite_at_heading_error_pi(psi_e):
    assert _all_finite(_law(psi_e=psi_e))


@pytest.mark.parametrize("path", [Circle(radius=2.0), Circle(radius=3.0, direction="cw"),
                                  Line(point=(0.0, 1.0), heading=0.3)])
@pytest.mark.parametrize("pose", [
    {}, {"v": 0.0}, {"x": 1e15, "y": -1e15}, {"psi": math.pi}, {"psi": -math.pi},
    {"s": 0.0}, {"s": 1e6},
])
def test_pose_controller_is_finite_at_edges(path, pose):
    out = _controller(path, **pose)
    assert set(out) == set(CONTROLLER_OUTPUTS)
    assert _all_finite(out)
    assert -math.pi < float(out["psi_e"]) <= math.pi


def test_pose_controller_is_finite_on_the_path_with_psi_e_equal_sigma():
    path = Circle(radius=2.0)
    # On the path at s = 0 with the path heading: y_e = 0, sigma = 0, psi_e = 0.
    out = _controller(path, x=2.0, y=0.0, psi=math.pi / 2, s=0.0)
    assert float(out["y_e"]) == pytest.approx(0.0, abs=1e-15)
    assert _all_finite(out)


def _sigma_reference(y_e, v, gains):
    with mpmath.workdps(50):
        y = mpmath.mpf(y_e)
        z = gains.k2 * y / (abs(y) + mpmath.mpf(gains.eps0))
        return float(-mpmath.sign(v) * mpmath.asin(z))


@pytest.mark.parametrize("k2", [1.0, 0.999999, 0.5])
@pytest.mark.parametrize("y_e", [1e-12, 1e-3, 0.5, 7.0, 1e4, 1e8, 1e12, 1e15, 1e300])
def test_sigma_is_accurate_for_any_finite_cross_track_error(k2, y_e):
    gains = Gains(k2=k2, eps0=0.5)
    for y in (y_e, -y_e):
        ref = _sigma_reference(y, 1.0, gains)
        assert _sigma(y, 1.0, gains) == pytest.approx(ref, rel=1e-15, abs=1e-300)


def test_asin_form_loses_accuracy_where_atan2_form_does_not():
    # The printed form -asin(k2 y/(|y|+eps0)) has slope 1/sqrt(1 - z^2) -> inf as z -> 1,
    # so one rounding of z costs ~sqrt(eps) in sigma; the atan2 form keeps full accuracy.
    gains = Gains(k2=1.0, eps0=0.5)
    y = 1e13
    ref = _sigma_reference(y, 1.0, gains)
    naive = -math.asin(gains.k2 * y / (abs(y) + gains.eps0))
    assert abs(naive - ref) > 1e-11
    assert abs(_sigma(y, 1.0, gains) - ref) <= 4e-16


def test_sigma_derivative_is_finite_where_asin_derivative_is_not():
    y = ca.SX.sym("y")
    gains = Gains(k2=1.0)
    dsigma = ca.Function("d", [y], [ca.jacobian(LAW.sigma(y, 1.0, gains, CASADI), y)])
    for value in (1e8, 1e15, 1e300):
        d = float(dsigma(value))
        assert math.isfinite(d) and d <= 0.0
        # Exact slope: -k2 eps0 / ((|y|+eps0) * sqrt(((1-k2)|y|+eps0)((1+k2)|y|+eps0))).
        exact = -gains.eps0 / ((value + gains.eps0) * math.sqrt(gains.eps0)
                               * math.sqrt(2 * value + gains.eps0))
        assert d == pytest.approx(exact, rel=1e-12)


def _delta_fn():
    p, q = ca.SX.sym("p"), ca.SX.sym("q")
    d = LAW.delta(p, q, CASADI)
    g = ca.gradient(d, ca.vertcat(p, q))
    return ca.Function("delta", [p, q], [d, g[0], g[1]])


@pytest.mark.parametrize("sigma", [-1.3, -0.2, 0.0, 0.6, 1.5])
@pytest.mark.parametrize("offset", [0.0, 1e-4, -1e-6, 1e-8, -1e-10, 1e-12, 1e-14, -1e-16,
                                    SINC_SERIES_RADIUS * 2, -SINC_SERIES_RADIUS * 2 * (1 + 1e-15)])
def test_delta_and_its_gradient_match_the_exact_values_near_the_diagonal(sigma, offset):
    psi = sigma + offset
    got = [float(v) for v in _delta_fn()(psi, sigma)]
    with mpmath.workdps(80):
        p, q = mpmath.mpf(psi), mpmath.mpf(sigma)
        if p == q:  # the exact limits on the diagonal
            ref = [mpmath.cos(q), -mpmath.sin(q) / 2, -mpmath.sin(q) / 2]
        else:
            f = lambda a, b: (mpmath.sin(a) - mpmath.sin(b)) / (a - b)  # noqa: E731
            ref = [f(p, q), mpmath.diff(lambda a: f(a, q), p), mpmath.diff(lambda b: f(p, b), q)]
    for g, r in zip(got, ref, strict=True):
        assert abs(g - float(r)) <= 1e-14


def test_delta_is_the_divided_difference_away_from_the_diagonal():
    rng = np.random.default_rng(3)
    p, q = rng.uniform(-3, 3, 200), rng.uniform(-3, 3, 200)
    keep = np.abs(p - q) > 0.5
    fn = _delta_fn()
    got = np.array([float(fn(a, b)[0]) for a, b in zip(p[keep], q[keep], strict=True)])
    np.testing.assert_allclose(got, (np.sin(p[keep]) - np.sin(q[keep])) / (p[keep] - q[keep]),
                               rtol=1e-13, atol=1e-15)


def test_sx_function_has_named_inputs_and_outputs():
    f = law_function()
    assert f.name_in()[:7] == ["x_e", "y_e", "psi_e", "v", "r", "s", "F"]
    assert f.name_out() == ["s_dot", "sigma", "delta", "phi", "phi_dot", "N"]


def test_law_in_float32_is_finite_at_the_edges():
    # The law evaluated in single precision through a numpy backend stays finite.
    from cpfkit.symbolic.backend import Ops

    f32 = np.float32

    def sinc(h):
        h = np.asarray(h, dtype=f32)
        small = np.abs(h) < f32(SINC_SERIES_RADIUS)
        safe = np.where(small, f32(1), h)
        h2 = h * h
        series = 1 - h2 / 6 * (1 - h2 / 20 * (1 - h2 / 42))
        return np.where(small, series, np.sin(safe) / safe).astype(f32)

    ops = Ops("numpy32", np.sin, np.cos, np.arctan2, np.sqrt, np.abs, np.sign, np.ceil, sinc,
              np.hypot, f32(np.pi), None)
    y = np.array([0, 1e-30, 1e15, -1e15, 3e38, 0.5], dtype=f32)
    g = Gains(k2=1.0)
    gains32 = type("G", (), {k: f32(v) for k, v in g.as_dict().items()})
    sigma = LAW.sigma(y, f32(1.0), gains32, ops)
    assert sigma.dtype == f32 and np.all(np.isfinite(sigma))
    for slope in LAW.sigma_slopes(y, f32(1.0), gains32, ops):
        assert slope.dtype == f32 and np.all(np.isfinite(slope))
    delta = LAW.delta(np.float32(0.3) + np.zeros(6, f32), sigma, ops)
    assert np.all(np.isfinite(delta))
