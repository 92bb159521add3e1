"""Figures: each function draws the data it is given, with labels and units, without pyplot."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from PIL import Image

from cpfkit.reports import figures as F
from cpfkit.reports.animation import animation_frames, write_animation
from cpfkit.simulation.scenario import default_scenario, parse_scenario
from cpfkit.simulation.simulate import simulate
from tests.test_simulation import CROSSING_DOC

BACKWARDS = CROSSING_DOC  # one robot that starts backwards: v crosses 0 once


@pytest.fixture(scope="module")
def paper(build_cache):
    return simulate(default_scenario().with_time(duration=20.0), backend="c", cache=build_cache)


def _ydata(line):
    return np.asarray(line.get_ydata(), dtype=float)


def test_figures_use_no_pyplot_state():
    code = ("import sys; from cpfkit.simulation.scenario import default_scenario; "
            "from cpfkit.simulation.simulate import simulate; "
            "from cpfkit.coordination import eigen_report; "
            "r = simulate(default_scenario().with_time(duration=1.0), backend='casadi'); "
            "r.plot(); eigen_report(r.scenario.graph, r.scenario.coordination).plot(); "
            "print('matplotlib.pyplot' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_paths_draw_trajectories_starts_and_final_headings_on_equal_axes(paper):
    p = F.plot_paths(paper)
    x, y = paper.series("x"), paper.series("y")
    for i in range(3):
        np.testing.assert_array_equal(p[f"robot {i + 1}"].get_xydata(),
                                      np.column_stack([x[:, i], y[:, i]]))
        assert p[f"start {i + 1}"].get_xydata().tolist() == [[x[0, i], y[0, i]]]
        assert p[f"final {i + 1}"].get_xydata().tolist() == [[x[-1, i], y[-1, i]]]
    # the circles: radius R_i about the origin
    for i, radius in enumerate((2.0, 3.0, 4.0)):
        path = p[f"path {i + 1}"].get_xydata()
        np.testing.assert_allclose(np.hypot(path[:, 0], path[:, 1]), radius, rtol=1e-12)
    np.testing.assert_array_equal(p["formation"].get_xydata(), np.column_stack([x[-1], y[-1]]))
    assert p.axes.get_aspect() == 1.0
    assert (p.axes.get_xlabel(), p.axes.get_ylabel()) == ("x [m]", "y [m]")
    assert "Fig. 4" in p.axes.get_title()
    with pytest.raises(TypeError):
        p.artists["extra"] = None  # the mapping is read-only


@pytest.mark.parametrize("psi", [0.0, 0.5, 2.0, -3.0, 40.0])
def test_the_heading_marker_points_along_psi(psi):
    marker = F.heading_marker(psi)
    tip = marker.get_transform().transform([marker.get_path().vertices[0]])[0]
    assert math.atan2(tip[1], tip[0]) == pytest.approx(math.remainder(psi, 2 * math.pi))


def test_speeds_and_their_targets(paper):
    p = F.plot_speeds(paper)
    for i, target in enumerate((0.2, 0.3, 0.4)):
        np.testing.assert_array_equal(_ydata(p[f"robot {i + 1}"]), paper.series("v")[:, i])
        assert _ydata(p[f"target {i + 1}"]).tolist() == [pytest.approx(target)] * 2
    assert p.axes.get_ylabel() == "v [m/s]" and p.axes.get_xlabel() == "t [s]"
    legend = [t.get_text() for t in p.axes.get_legend().get_texts()]
    assert legend == ["robot 1", "robot 2", "robot 3", "targets R_i v_L"]


def test_coordination_errors_as_in_the_paper_and_over_every_edge(paper):
    xi = paper.series("xi")
    paper_view = F.plot_coordination_errors(paper)
    assert sorted(paper_view.artists) == ["xi_1-xi_2", "xi_1-xi_3"]
    np.testing.assert_array_equal(_ydata(paper_view["xi_1-xi_3"]), xi[:, 0] - xi[:, 2])
    assert paper_view.axes.get_ylabel() == "xi_1 - xi_j [rad]"
    edges = F.plot_coordination_errors(paper, edges=True, log=True, tolerance=1e-3)
    assert sorted(edges.artists) == ["tolerance", "xi_1-xi_2", "xi_2-xi_3", "xi_3-xi_1"]
    np.testing.assert_array_equal(_ydata(edges["xi_3-xi_1"]),
                                  np.maximum(np.abs(xi[:, 2] - xi[:, 0]), F.LOG_FLOOR))
    assert edges.axes.get_yscale() == "log"
    assert _ydata(edges["tolerance"]).tolist() == [1e-3, 1e-3]
    # one colour per pair of robots, in both views
    assert paper_view["xi_1-xi_2"].get_color() == edges["xi_1-xi_2"].get_color()
    assert paper_view["xi_1-xi_3"].get_color() == edges["xi_3-xi_1"].get_color()
    assert len({edges[k].get_color() for k in ("xi_1-xi_2", "xi_2-xi_3", "xi_3-xi_1")}) == 3


def test_path_errors(paper):
    p = F.plot_path_errors(paper)
    np.testing.assert_array_equal(_ydata(p["robot 2"]), paper.series("y_e")[:, 1])
    assert p.axes.get_ylabel() == "y_e [m]"
    log = F.plot_path_errors(paper, log=True)
    np.testing.assert_array_equal(_ydata(log["robot 2"]),
                                  np.maximum(np.abs(paper.series("y_e")[:, 1]), F.LOG_FLOOR))
    assert log.axes.get_ylabel() == "|y_e| [m]"


def test_lyapunov_functions_and_the_crossings_of_v_zero(paper, build_cache):
    p = F.plot_lyapunov(paper)
    series = paper.lyapunov()
    np.testing.assert_array_equal(_ydata(p["V 1"]), np.maximum(series.V[:, 0], 1e-30))
    np.testing.assert_array_equal(_ydata(p["V2 3"]), np.maximum(series.V2[:, 2], 1e-30))
    assert p.axes.get_yscale() == "log"
    assert not [k for k in p.artists if k.startswith("crossing")]
    backwards = simulate(parse_scenario(BACKWARDS), backend="c", cache=build_cache)
    q = F.plot_lyapunov(backwards)
    (crossing,) = backwards.crossings
    assert np.asarray(q["crossing 1"].get_xdata()).tolist() == [crossing.time] * 2


def test_controls(paper):
    for name in ("F", "N"):
        p = F.plot_controls(paper, control=name)
        np.testing.assert_array_equal(_ydata(p["robot 3"]), paper.series(name)[:, 2])
        assert "[N" in p.axes.get_ylabel()
    with pytest.raises(ValueError, match=r"control must be 'F' or 'N', got 'x'"):
        F.plot_controls(paper, control="x")


def test_a_given_axes_is_drawn_into(paper):
    ax = Figure().add_subplot()
    p = F.plot_speeds(paper, ax)
    assert p.axes is ax and p.figure is ax.figure


def test_overview_and_result_plot(paper):
    overview = paper.plot()
    assert isinstance(overview.figure, Figure)
    axes = [overview.paths.axes, overview.speeds.axes, overview.coordination.axes,
            overview.path_errors.axes]
    assert all(isinstance(ax, Axes) for ax in axes) and len(set(axes)) == 4
    assert all(ax.figure is overview.figure for ax in axes)
    with pytest.raises(ValueError, match=r"needs 4 axes, got 1"):
        F.plot_overview(paper, [axes[0]])


def test_long_fleets_are_drawn_at_a_stride(paper, monkeypatch):
    monkeypatch.setattr(F, "MAX_POINTS", 1000)
    p = F.plot_speeds(paper)
    step = -(-paper.t.size * 3 // 1000)
    np.testing.assert_array_equal(_ydata(p["robot 1"]), paper.series("v")[::step, 0])


def test_animation_is_a_gif_of_the_fleet(paper, tmp_path):
    out = write_animation(paper, tmp_path / "fleet.gif", frames=12, fps=10)
    with Image.open(out) as gif:
        assert gif.format == "GIF" and gif.n_frames == 12
        gif.seek(11)
        assert gif.info["duration"] == 100
    frames = animation_frames(paper, 12)
    assert frames[0] == 0 and frames[-1] == paper.t.size - 1


