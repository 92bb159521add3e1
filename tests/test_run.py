"""``cpfkit run``: one command writes the report, the figures and the C package.

The default scenario runs once for the module; the two failing examples run
through the command line. The report's numbers are compared with those of
``cpfkit eigen --format json`` and ``cpfkit simulate``.
"""

from __future__ import annotations

import dataclasses
import json
import multiprocessing
import os
import re
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from cpfkit.cli.main import main
from cpfkit.codegen.package import generate_package, library_sources
from cpfkit.coordination.analysis import eigen_report
from cpfkit.errors import CodegenError
from cpfkit.reports import run as run_module
from cpfkit.reports.eigen import eigenvalue_rows, summary_rows
from cpfkit.reports.run import run
from cpfkit.reports.run_report import write_figures
from cpfkit.reports.run_result import STAGES
from cpfkit.reports.verification import format_claims
from cpfkit.simulation.scenario import Robot, Scenario, default_scenario, load_scenario
from cpfkit.simulation.simulate import simulate
from cpfkit.symbolic.path import Circle
from tests._html import check_self_contained_html

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
FIGURES = ("fig4_paths", "fig4_speeds", "fig5_coordination", "fig5_path_errors", "lyapunov",
           "controls", "rates", "eigenvalues")


@pytest.fixture(scope="module")
def default_run(tmp_path_factory, build_cache):
    out = tmp_path_factory.mktemp("run") / "cpfkit-run"
    stages = []
    result = run(None, out, jobs=2, cache=build_cache,
                 on_stage=lambda *event: stages.append(event))
    return result, out, stages


def test_the_default_design_holds(default_run):
    result, out, _ = default_run
    assert result.ok and result.exit_code == 0 and result.failures == ()
    assert all(c.passed for c in result.claims) and len(result.claims) == 16
    assert result.eigen.coordinated
    for name in ("report.md", "report.html", "summary.json", "trajectory.csv"):
        assert (out / name).is_file()
    for name in FIGURES:
        with Image.open(out / "figures" / f"{name}.png") as image:
            image.verify()
    assert sorted(p.name for p in (out / "c").iterdir()) == sorted(result.package.files)
    assert not multiprocessing.active_children()


def test_default_scenario_ends_coordinated_on_the_paths(default_run):
    """Acceptance: coordination errors and |y_e| below 1e-6, speeds within 1e-6 of R_i v_L."""
    summary = json.loads((default_run[1] / "summary.json").read_text())
    errors = summary["simulation"]["final_errors"]
    assert errors["max_abs_coordination_error"] < 1e-6
    assert max(abs(y) for y in errors["y_e"]) < 1e-6
    assert max(abs(e) for e in errors["eta"]) < 1e-6  # eta = v - R v_L (eq. 8)
    assert summary["simulation"]["speed_targets"] == pytest.approx([0.2, 0.3, 0.4])


def test_summary_json_is_the_result_summary(default_run):
    result, out, _ = default_run
    summary = json.loads((out / "summary.json").read_text())
    assert summary == json.loads(json.dumps(result.summary()))
    assert set(summary) == {"cpfkit", "scenario", "verdict", "claims", "eigen", "simulation",
                            "simulation_error", "codegen", "files", "stage_seconds",
                            "claim_workers", "rates"}
    assert summary["verdict"] == {"ok": True, "text": result.verdict, "failures": []}
    assert set(summary["stage_seconds"]) == {*STAGES, "total"}
    assert [c["id"] for c in summary["claims"]] == [c.id for c in result.claims]
    # the objects of `cpfkit verify --format json`
    verify_json = json.loads(format_claims(list(result.claims), "json"))
    assert summary["claims"] == verify_json
    for rel in summary["files"].values():
        assert (out / rel).is_file()


def test_the_report_shows_predicted_beside_measured_rates(default_run):
    _result, out, _ = default_run
    rates = json.loads((out / "summary.json").read_text())["rates"]
    assert [r["error"] for r in rates] == [f"path following, robot {i}" for i in (1, 2, 3)] + [
        "coordination"]
    governed = [r for r in rates if r["governs"]]
    assert len(governed) >= 3 and all(r["agree"] for r in governed)
    assert rates[0]["predicted"] == pytest.approx(0.367956, abs=1e-6)  # claim L1's rate
    report = (out / "report.md").read_text()
    assert "### Convergence rates: predicted and measured" in report
    assert "| path following, robot 1 | 0.368 |" in report


def test_the_eigen_report_is_that_of_cpfkit_eigen(default_run, capsys):
    summary = json.loads((default_run[1] / "summary.json").read_text())
    code = main(["eigen", "--edges", "1:2,2:3,3:1", "-a", "2", "-b", "1", "--radii", "2,3,4",
                 "--exact", "--link-failures", "--format", "json"])
    assert code == 0
    # the run knows the paths too: whether Proposition 2 covers the formation over them
    formation = summary["eigen"].pop("formation")
    assert formation["covered"] is True and "lines and circles" in formation["reason"]
    assert json.loads(capsys.readouterr().out) == {**summary["eigen"], "formation": None}


def test_the_simulation_is_that_of_cpfkit_simulate(default_run, tmp_path, build_cache,
                                                   monkeypatch, capsys):
    monkeypatch.setenv("CPFKIT_CACHE_DIR", str(build_cache))
    out = default_run[1]
    assert main(["simulate", "--out", str(tmp_path / "sim")]) == 0
    capsys.readouterr()
    alone = json.loads((tmp_path / "sim" / "summary.json").read_text())
    in_run = json.loads((out / "summary.json").read_text())["simulation"]
    for summary in (alone, in_run):
        assert isinstance(summary.pop("wall_time_s"), float)
    assert in_run == alone
    csv = (tmp_path / "sim" / "trajectory.csv").read_bytes()
    assert (out / "trajectory.csv").read_bytes() == csv


def test_the_c_package_is_the_one_that_simulated(default_run):
    result, out, _ = default_run
    package = generate_package(default_scenario())
    assert package.files == result.package.files
    for name, text in package.files.items():
        assert (out / "c" / name).read_text(encoding="utf-8") == text
    # the simulation ran the library built from the same code: the files differ only by the
    # hash of their inputs in the provenance banners, which for the package covers the scenario
    library = library_sources("double")
    assert library.input_hash != package.input_hash
    for name, text in library.files.items():
        assert package.files[name].replace(package.input_hash, "sha") == \
            text.replace(library.input_hash, "sha")


def _md(text: str) -> str:
    return text.replace("|", "\\|")


def test_the_report_shows_the_numbers_of_the_results(default_run):
    result, out, _ = default_run
    md = (out / "report.md").read_text()
    lines = md.splitlines()
    summary = json.loads((out / "summary.json").read_text())
    assert lines[0] == "# cpfkit run: built-in paper_section4.toml"
    assert lines[2] == f"**Verdict: {summary['verdict']['text']}**"
    for quantity, value in summary_rows(result.eigen):
        assert f"| {_md(quantity)} | {_md(value)} |" in lines
    rows, _ = eigenvalue_rows(result.eigen)
    for row in rows:
        assert "| " + " | ".join(_md(c) for c in row) + " |" in lines
    sim = summary["simulation"]
    assert f"**Settled at t = {sim['settling']['time']:g} s: every error below 0.001" in md
    err = sim["final_errors"]
    for i in range(3):
        assert (f"| {i + 1} | {err['x_e'][i]:.3e} | {err['y_e'][i]:.3e} | "
                f"{err['psi_e'][i]:.3e} | {err['eta'][i]:.3e} | {sim['final_speeds'][i]:.4g} "
                f"| {sim['speed_targets'][i]:.4g} |") in lines
        F, N = sim["peaks"]["F"][i], sim["peaks"]["N"][i]
        assert (f"| {i + 1} | {F['value']:.4g} | {F['time']:.4g} | {N['value']:.4g} | "
                f"{N['time']:.4g} |") in lines
    for claim in summary["claims"]:
        assert f"| {claim['id']} | {claim['equation']} | {claim['method']} | yes |" in md
    for name in FIGURES:
        assert f"![{result.captions[name]}](figures/{name}.png)" in lines
    for name, size in summary["codegen"]["files"].items():
        assert f"| {name} | {size} |" in lines
    assert "make -C c" in lines


def test_report_html_is_self_contained_and_parses(default_run):
    html = (default_run[1] / "report.html").read_text(encoding="utf-8")
    assert check_self_contained_html(html) == len(FIGURES)
    assert "Verdict: the design holds" in html


def test_each_stage_is_announced_with_its_time(default_run):
    result, _, stages = default_run
    assert stages[0][:2] == ("claims", None)
    finished = {name: seconds for name, seconds, _ in stages if seconds is not None}
    assert set(finished) == set(STAGES)
    assert finished == {k: v for k, v in result.stage_seconds.items() if k in STAGES}
    assert stages[-1][0] == "report"


def test_other_figure_formats_are_embedded_in_the_html(default_run, tmp_path):
    from cpfkit.reports.run_report import run_figures

    result = default_run[0]
    figures = run_figures(None, result.eigen)
    for fmt, mime in (("svg", "image/svg+xml"), ("pdf", "image/png")):
        root = tmp_path / fmt
        root.mkdir()
        written = write_figures(figures, root, fmt)
        assert written.files == {"eigenvalues": f"figures/eigenvalues.{fmt}"}
        assert (root / "figures" / f"eigenvalues.{fmt}").stat().st_size > 0
        assert written.images["figures/eigenvalues." + fmt][0] == mime
    with pytest.raises(ValueError, match=r"figure format must be one of png, svg, pdf"):
        write_figures(figures, tmp_path, "jpg")


# ----------------------------------------------------------------------------- examples
def _run_cli(args, capsys):
    code = main(["run", *args])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_gains_that_violate_17_exit_1_and_the_errors_grow(tmp_path, build_cache, monkeypatch,
                                                          capsys):
    monkeypatch.setenv("CPFKIT_CACHE_DIR", str(build_cache))
    out = tmp_path / "v17"
    out.mkdir()
    (out / "old.txt").write_text("replaced by --force")
    code, stdout, err = _run_cli(["--scenario", str(EXAMPLES / "violates17.toml"), "--out",
                                  str(out), "--force", "--format", "json", "--jobs", "2"], capsys)
    assert code == 1
    summary = json.loads(stdout)
    assert not (out / "old.txt").exists() and (out / "report.md").is_file()
    failures = summary["verdict"]["failures"]
    assert any(f.startswith("(17) fails: a^2/b = 0.4545 is not above max Im(mu)^2/Re(mu) = 0.5 "
                            "(margin -0.04545); b must be below b_max = 2") for f in failures)
    assert summary["eigen"]["condition17"]["holds"] is False
    assert summary["eigen"]["spectral_abscissa"] > 0
    assert "(17) fails" in (out / "report.md").read_text()
    assert "claims" in err and "figures" in err  # the stage lines went to stderr
    # the coordination errors grow: the figure plots these values
    result = simulate(load_scenario(EXAMPLES / "violates17.toml"), cache=build_cache)
    _, errors = result.coordination_errors()
    late = np.abs(errors[result.t >= 180]).max()
    early = np.abs(errors[(result.t >= 30) & (result.t <= 50)]).max()
    assert late > 10 * early


def test_a_graph_without_a_globally_reachable_vertex_names_its_sink_components(
        tmp_path, build_cache, monkeypatch, capsys):
    monkeypatch.setenv("CPFKIT_CACHE_DIR", str(build_cache))
    out = tmp_path / "split"
    code, stdout, _ = _run_cli(["--scenario", str(EXAMPLES / "unreachable.toml"), "--out",
                                str(out), "--animate", "--jobs", "2"], capsys)
    assert code == 1
    assert ("no globally reachable vertex: the sink components {1, 2}, {3, 4} hear no one "
            "outside themselves and cannot agree on xi") in stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["eigen"]["sink_sets"] == [[1, 2], [3, 4]]
    assert len(summary["verdict"]["failures"]) == 1  # (17) itself holds: sigma(L) is real
    with Image.open(out / "fleet.gif") as gif:
        assert gif.n_frames > 10
    # the pairs agree within themselves and settle at different xi
    result = simulate(load_scenario(EXAMPLES / "unreachable.toml"), cache=build_cache)
    xi = result.series("xi")
    assert abs(xi[-1, 0] - xi[-1, 1]) < 1e-6 and abs(xi[-1, 2] - xi[-1, 3]) < 1e-6
    gap = xi[:, 0] - xi[:, 2]
    assert abs(gap[-1]) > 1.0 and abs(gap[-1] - gap[-1000]) < 1e-9


@pytest.mark.parametrize("name", ["triangle", "inline5", "figure_eight", "lawnmower",
                                  "racetrack"])
def test_converging_examples_hold(name, default_run, build_cache):
    """These use the default gains k1..k4, eps0, so the claims of the default run are theirs."""
    scenario = load_scenario(EXAMPLES / f"{name}.toml")
    assert scenario.gains == default_scenario().gains
    simulation = simulate(scenario, cache=build_cache)
    eigen = eigen_report(scenario.graph, scenario.coordination,
                         radii=[r.path.radius for r in scenario.robots], exact=True,
                         link_failures=True)
    result = dataclasses.replace(default_run[0], scenario=scenario, eigen=eigen,
                                 simulation=simulation)
    assert result.failures == ()
    summary = simulation.summary()
    # N jumps at the joints of the racetrack's transitions: each RK4 step across one leaves an
    # O(dt) error that decays (see test_curves); the C^3 paths settle to 1e-10.
    tol = 1e-5 if name == "racetrack" else 1e-6
    assert summary["final_errors"]["max_abs_coordination_error"] < tol
    assert max(abs(y) for y in summary["final_errors"]["y_e"]) < tol
    np.testing.assert_allclose(simulation.series("v")[-1], simulation.speed_targets(), atol=tol)
    if name == "inline5":
        edges = scenario.graph.edge_list()
        assert not any((j, i) in edges for i, j in edges)  # no bidirectional link
        x, y = simulation.series("x")[-1], simulation.series("y")[-1]
        angles = np.arctan2(y, x)
        assert np.ptp(angles) < 1e-6  # in line: one ray from the centre
    elif name == "triangle":
        x = simulation.series("x")[-1]
        assert x[0] - x[1] == pytest.approx(4.0, abs=1e-6)  # robot 1 leads by 4 m
        assert x[1] == pytest.approx(x[2], abs=1e-6)
    elif name == "racetrack":  # copies scaled by 1 and 1.4 about the centre (6, 2.5663)
        x, y = simulation.series("x")[-1], simulation.series("y")[-1]
        np.testing.assert_allclose(x[1] - 6.0, 1.4 * (x[0] - 6.0), atol=1e-4)
        np.testing.assert_allclose(y[1] - 2.5663, 1.4 * (y[0] - 2.5663), atol=1e-4)
    else:  # translated copies of one curve: the robots keep the translations between them
        assert scenario.formation.covered
        x, y = simulation.series("x")[-1], simulation.series("y")[-1]
        step = 6.0 if name == "figure_eight" else 1.0
        np.testing.assert_allclose(np.diff(x), 0.0, atol=1e-6)
        np.testing.assert_allclose(np.diff(y), step, atol=1e-6)


# ----------------------------------------------------------------------------- contract
def test_a_non_empty_out_is_kept_without_force(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    code, _, err = _run_cli(["--out", str(out)], capsys)
    assert code == 2
    assert "is not empty; use --force to replace it" in err and "Traceback" not in err
    assert [p.name for p in out.iterdir()] == ["keep.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_a_bad_scenario_writes_nothing(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text((EXAMPLES / "triangle.toml").read_text().replace("speed = 0.5",
                                                                     "speed = -0.5"))
    code, _, err = _run_cli(["--scenario", str(bad), "--out", str(tmp_path / "out")], capsys)
    assert code == 2
    assert "error: leader.speed must be > 0, got -0.5" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]


def test_a_failed_run_leaves_no_partial_directory(tmp_path, monkeypatch, capsys):
    def broken(*args, **kwargs):
        raise CodegenError("compiler exploded")

    monkeypatch.setattr(run_module, "simulate", broken)
    code, _, err = _run_cli(["--out", str(tmp_path / "out"), "--jobs", "2"], capsys)
    assert code == 2 and "compiler exploded" in err
    assert list(tmp_path.iterdir()) == []
    assert not multiprocessing.active_children()


def test_run_options_are_checked(tmp_path, capsys):
    with pytest.raises(run_module.RunError, match=r"figure_format must be one of png, svg, pdf, "
                                                  r"got 'gif'"):
        run(None, tmp_path / "x", figure_format="gif")
    code, _, err = _run_cli(["--out", str(tmp_path / "y"), "--jobs", "0"], capsys)
    assert code == 2 and "error: --jobs must be an integer >= 1, got 0" in err
    assert list(tmp_path.iterdir()) == []


def test_run_help_states_the_conventions():
    out = subprocess.run([sys.executable, "-m", "cpfkit", "run", "--help"], capture_output=True,
                         text=True, check=True).stdout
    assert "vehicle i receives" in out and "L = D - A" in out
    assert re.search(r"--figure-format \{png,svg,pdf\}", out)
    assert "Exit 0 when all claims hold" in out


def test_the_committed_sample_report_is_the_default_run(default_run):
    """docs/run was written by `cpfkit run`: its numbers are those of a run today."""
    sample = json.loads((ROOT / "docs" / "run" / "summary.json").read_text())
    today = json.loads((default_run[1] / "summary.json").read_text())
    for summary in (sample, today):
        summary["simulation"].pop("wall_time_s")
        for claim in summary["claims"]:
            claim.pop("seconds")
    assert sample["eigen"] == today["eigen"] and sample["verdict"] == today["verdict"]
    assert sample["claims"] == today["claims"]
    assert _close(sample["simulation"], today["simulation"])
    assert sorted(p.name for p in (ROOT / "docs" / "run" / "figures").iterdir()) == \
        sorted(f"{name}.png" for name in FIGURES)


def _close(a, b) -> bool:
    """Equal data, floats within 1e-12 (the numbers are deterministic up to libm rounding)."""
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_close(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return len(a) == len(b) and all(_close(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) and isinstance(b, float):
        return abs(a - b) <= 1e-12 * max(1.0, abs(a))
    return a == b


# ----------------------------------------------------------------------------- the other exits
class _GivenClaims:
    """Stands in for ClaimRun where a test is about the other stages: gives known results."""

    def __init__(self, results):
        self._results = list(results)
        self.jobs, self.in_background, self.seconds = 1, False, 0.0

    def __call__(self, ids=None, context=None, jobs=None):
        return self

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return None

    def results(self):
        return self._results


@pytest.fixture
def given_claims(default_run, monkeypatch, build_cache):
    monkeypatch.setenv("CPFKIT_CACHE_DIR", str(build_cache))

    def use(results=None):
        monkeypatch.setattr(run_module, "ClaimRun",
                            _GivenClaims(default_run[0].claims if results is None else results))

    return use


def test_a_speed_that_reaches_zero_fails_the_run(tmp_path, given_claims, capsys):
    from tests.test_simulation import CROSSING_DOC

    given_claims()
    scenario = tmp_path / "backwards.toml"
    scenario.write_text(_toml(CROSSING_DOC))
    code, stdout, _ = _run_cli(["--scenario", str(scenario), "--out", str(tmp_path / "o")],
                               capsys)
    assert code == 1
    assert "a speed reached v = 0 (outside Proposition 1): robot 1 at t = " in stdout
    md = (tmp_path / "o" / "report.md").read_text()
    assert "1 crossing (sign(v) changes" in md and "| 1 | " in md


def test_a_diverging_simulation_is_reported_not_raised(tmp_path, given_claims):
    given_claims()
    robot = Robot(Circle(radius=2.0), x=0.0, y=-5.0, psi=0.0, v=0.2)
    scenario = Scenario([robot], [], dt=5.0, duration=500.0, name="dt too large")
    result = run(scenario, tmp_path / "o")
    assert result.exit_code == 1 and result.simulation is None
    assert result.failures[-1].startswith("the simulation diverged: integration diverged: "
                                          "state of robot(s) [1] not finite at t = ")
    md = (tmp_path / "o" / "report.md").read_text()
    assert "**The integration diverged: integration diverged" in md
    assert sorted(result.files) == ["eigenvalues", "report.html", "report.md", "summary.json"]
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["simulation"] is None
    assert check_self_contained_html((tmp_path / "o" / "report.html").read_text()) == 1


def test_a_failing_claim_fails_the_run_and_is_named(tmp_path, default_run, given_claims):
    claims = [dataclasses.replace(c, passed=False) if c.id == "V1" else c
              for c in default_run[0].claims]
    given_claims(claims)
    result = run(None, tmp_path / "o", figure_format="svg")
    assert result.exit_code == 1 and result.failures == ("claims fail: V1",)
    md = (tmp_path / "o" / "report.md").read_text()
    assert "| V1 | (5), (6) | exact+sampled | NO |" in md and "15 of 16 claims hold" in md
    assert "the claims are checked in this process after the other stages" in md
    html = (tmp_path / "o" / "report.html").read_text()
    assert check_self_contained_html(html) == len(FIGURES)
    assert html.count('src="data:image/svg+xml;base64,') == len(FIGURES)
    assert "](figures/fig4_paths.svg)" in md


def test_pdf_figures_are_linked_and_embedded_as_png(tmp_path, given_claims, capsys):
    given_claims()
    code, stdout, _ = _run_cli(["--out", str(tmp_path / "o"), "--figure-format", "pdf"],
                               capsys)
    assert code == 0
    assert stdout.splitlines()[0].startswith("verdict: the design holds: all 16 claims hold")
    assert stdout.splitlines()[1].startswith(f"report: {tmp_path / 'o' / 'report.html'}")
    out = tmp_path / "o"
    assert (out / "figures" / "fig4_paths.pdf").read_bytes().startswith(b"%PDF")
    md = (out / "report.md").read_text()
    assert "(PDF)](figures/fig4_paths.pdf)" in md and "![" not in md
    html = (out / "report.html").read_text()
    assert html.count('src="data:image/png;base64,') == len(FIGURES) and \
        check_self_contained_html(html) == len(FIGURES)


def _toml(doc: dict) -> str:
    """A small TOML writer for the scenario dictionaries of the tests."""
    def value(v):
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{k} = {value(x)}" for k, x in v.items()) + " }"
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        if isinstance(v, str):
            return json.dumps(v)
        return repr(float(v)) if isinstance(v, float) else str(v)

    lines = []
    for table, content in doc.items():
        if table == "robots":
            for robot in content:
                lines += ["[[robots]]", *(f"{k} = {value(v)}" for k, v in robot.items())]
        else:
            lines += [f"[{table}]", *(f"{k} = {value(v)}" for k, v in content.items())]
    return "\n".join(lines) + "\n"


def test_an_out_that_cannot_be_created_is_bad_input(tmp_path, capsys):
    (tmp_path / "afile").write_text("x")
    code, _, err = _run_cli(["--out", str(tmp_path / "afile" / "sub")], capsys)
    assert code == 2 and "cannot be created" in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


def test_a_failed_run_removes_the_parents_it_made(tmp_path, monkeypatch, capsys):
    def broken(*args, **kwargs):
        raise CodegenError("compiler exploded")

    monkeypatch.setattr(run_module, "simulate", broken)
    code, _, _ = _run_cli(["--out", str(tmp_path / "new" / "deeper" / "out"), "--jobs", "1"],
                          capsys)
    assert code == 2 and list(tmp_path.iterdir()) == []


def test_the_output_directory_follows_the_umask(default_run):
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE(default_run[1].stat().st_mode) == 0o777 & ~mask
