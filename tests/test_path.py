"""Path geometry and Serret-Frenet errors follow CONVENTIONS.md."""

import math

import numpy as np
import pytest

from cpfkit import ScenarioError
from cpfkit.symbolic.backend import CASADI
from cpfkit.symbolic.frenet import frenet_errors, wrap_angle
from cpfkit.symbolic.path import Circle, Line

S_VALUES = [-7.3, 0.0, 0.4, 2.5, 31.0]


def _num(x):
    return float(x)


@pytest.mark.parametrize("s", S_VALUES)
def test_ccw_circle_matches_the_convention_formula(s):
    c, R, th0 = (1.5, -2.0), 3.0, 0.7
    path = Circle(center=c, radius=R, direction="ccw", start_angle=th0)
    px, py = path.position(s, CASADI)
    assert _num(px) == pytest.approx(c[0] + R * math.cos(th0 + s / R), abs=1e-13)
    assert _num(py) == pytest.approx(c[1] + R * math.sin(th0 + s / R), abs=1e-13)
    assert _num(path.tangent_angle(s, CASADI)) == pytest.approx(th0 + s / R + math.pi / 2)
    assert _num(path.curvature(s, CASADI)) == pytest.approx(1 / R)
    assert path.xi(s) == pytest.approx(s / R)


@pytest.mark.parametrize("s", S_VALUES)
def test_cw_circle_matches_the_convention_formula(s):
    c, R, th0 = (0.0, 0.0), 2.0, -0.3
    path = Circle(center=c, radius=R, direction="cw", start_angle=th0)
    px, py = path.position(s, CASADI)
    assert _num(px) == pytest.approx(R * math.cos(th0 - s / R), abs=1e-13)
    assert _num(py) == pytest.approx(R * math.sin(th0 - s / R), abs=1e-13)
    assert _num(path.tangent_angle(s, CASADI)) == pytest.approx(th0 - s / R - math.pi / 2)
    assert _num(path.curvature(s, CASADI)) == pytest.approx(-1 / R)


@pytest.mark.parametrize("s", S_VALUES)
def test_line_matches_the_convention_formula(s):
    path = Line(point=(1.0, 2.0), heading=0.4)
    px, py = path.position(s, CASADI)
    assert _num(px) == pytest.approx(1.0 + s * math.cos(0.4), abs=1e-13)
    assert _num(py) == pytest.approx(2.0 + s * math.sin(0.4), abs=1e-13)
    assert _num(path.curvature(s, CASADI)) == 0.0
    assert path.radius == 1.0 and path.xi(s) == s


def test_robot_left_of_the_path_has_positive_cross_track_error():
    path = Line(point=(0.0, 0.0), heading=0.0)
    x_e, y_e, psi_e = frenet_errors(2.0, 0.5, 0.1, 1.0, path, CASADI)
    assert (_num(x_e), _num(y_e), _num(psi_e)) == pytest.approx((1.0, 0.5, 0.1))


def test_robot_inside_a_ccw_circle_is_to_the_left():
    path = Circle(radius=2.0)
    # At s = 0 the frame is at (2, 0) heading +y; the centre side is the left.
    _, y_e, _ = frenet_errors(1.0, 0.0, math.pi / 2, 0.0, path, CASADI)
    assert _num(y_e) == pytest.approx(1.0)
    _, y_e_cw, _ = frenet_errors(1.0, 0.0, -math.pi / 2, 0.0, Circle(radius=2.0, direction="cw"),
                                 CASADI)
    assert _num(y_e_cw) == pytest.approx(-1.0)


@pytest.mark.parametrize(("angle", "wrapped"), [
    (math.pi, math.pi), (-math.pi, math.pi), (3 * math.pi, math.pi), (0.0, 0.0),
    (2 * math.pi + 0.5, 0.5), (-2 * math.pi - 0.5, -0.5), (math.pi + 1e-9, -math.pi + 1e-9),
])
def test_wrap_angle_maps_to_half_open_interval(angle, wrapped):
    got = _num(wrap_angle(angle, CASADI))
    assert got == pytest.approx(wrapped, abs=1e-12)
    assert -math.pi < got <= math.pi


def test_wrap_angle_in_float32_stays_in_range():
    from cpfkit.symbolic.backend import Ops
    np_ops = Ops("numpy32", np.sin, np.cos, np.arctan2, np.sqrt, np.abs, np.sign, np.ceil,
                 None, np.hypot, np.float32(np.pi), None)
    angles = np.linspace(-20, 20, 4001, dtype=np.float32)
    got = wrap_angle(angles, np_ops)
    assert got.dtype == np.float32
    assert np.all(np.isfinite(got)) and np.all(np.abs(got) <= np.float32(np.pi) * (1 + 1e-6))


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"radius": 0.0}, r"^path\.radius must be > 0, got 0\.0$"),
    ({"radius": math.inf}, r"^path\.radius must be finite, got inf$"),
    ({"direction": "left"}, r"^path\.direction must be 'ccw' or 'cw', got 'left'$"),
    ({"center": (1.0,)}, r"^path\.center must be a pair \[x, y\], got \(1\.0,\)$"),
    ({"center": 3.0}, r"^path\.center must be a pair \[x, y\], got 3\.0$"),
    ({"center": (0.0, math.nan)}, r"^path\.center\[1\] must be finite, got nan$"),
    ({"start_angle": "a"}, r"^path\.start_angle must be a finite real number, got 'a'$"),
])
def test_circle_validation(kwargs, message):
    with pytest.raises(ScenarioError, match=message):
        Circle(**kwargs)


def test_line_validation():
    with pytest.raises(ScenarioError, match=r"^path\.heading must be finite, got nan$"):
        Line(heading=math.nan)
    with pytest.raises(ScenarioError, match=r"^path\.point must be a pair"):
        Line(point=(1.0, 2.0, 3.0))
