"""``cpfkit design``: exit codes, the written scenario, and bad input (exit 2, no traceback,
nothing written)."""

from __future__ import annotations

import json

import pytest

from cpfkit.cli.main import main
from cpfkit.simulation.scenario import load_scenario, scenario_source
from cpfkit.symbolic.linearisation import local_rate


def test_the_fastest_design_is_written_and_reads_back(tmp_path, capsys):
    out = tmp_path / "designed.toml"
    assert main(["design", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "coordination loop, A_cl (20)" in text and "claim L1" in text
    assert "measured: one simulation of the designed scenario" in text
    assert "verdict: designed" in text
    assert "yes (within 10 %)" in text  # some prediction was checked, and held
    designed = load_scenario(out)
    # the written gains are the reported ones, and they are faster than the scenario's
    assert local_rate(0.2, 0.5, designed.gains.as_dict()) > 0.7
    original = scenario_source()[0]
    kept = [line for line in original.splitlines() if line.startswith("#")]
    assert all(line in out.read_text() for line in kept)  # comments kept


def test_a_target_met_and_the_json(capsys):
    assert main(["design", "--target-rate", "0.5", "--format", "json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["met"] and data["target"] == 0.5
    assert data["coordination"]["rate"] >= 0.5 and data["path_following"]["rate"] >= 0.5
    assert data["predicted"]["coordination_errors"] >= 0.5
    rows = data["measured"]["rows"]
    assert [r["error"] for r in rows][-1] == "coordination"
    assert all(r["agree"] is not False for r in rows)


def test_an_unreachable_target_exits_1_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "designed.toml"
    code = main(["design", "--target-rate", "3", "--a-max", "4", "--no-measure",
                 "--out", str(out)])
    assert code == 1
    captured = capsys.readouterr()
    assert "NO design within the bounds meets the target 3 1/s" in captured.out
    assert "the best reachable rates are 1 1/s (coordination)" in captured.out
    assert "the coordination and the path-following loops fall short" in captured.out
    assert "nothing written" in captured.err and not out.exists()


def test_limits_are_kept(capsys):
    assert main(["design", "--force-max", "2", "--torque-max", "6", "--eps0", "0.2:0.5",
                 "--no-measure", "--format", "json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["coordination"]["force_per_unit_error"] <= 2 + 1e-9
    assert data["path_following"]["torque_per_unit_error"] <= 6 + 1e-9
    assert 0.2 <= data["gains"]["eps0"] <= 0.5


def test_a_target_the_box_reaches_is_met_and_the_search_is_reported(capsys):
    argv = ["design", "--eps0", "0.1:0.5", "--target-rate", "2.4", "--b-max", "20",
            "--no-measure"]
    assert main([*argv, "--format", "json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["met"] and data["path_following"]["rate"] >= 2.4
    assert data["path_following"]["best_rate"] > 2.45  # the former design's best was 2.374
    for loop in ("coordination", "path_following"):
        search = data[loop]["search"]
        assert set(search) == {"method", "proved", "best", "local_solves", "reached_best",
                               "sample_points", "seeds", "sample_best", "statement"}
        assert search["best"] == data[loop]["best_rate"] and search["proved"] is False
        assert 1 <= search["reached_best"] <= search["local_solves"]
        assert "Not proved" in search["statement"]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert text.count("  search: best of ") == 2
    assert f"  search: {data['path_following']['search']['statement']}" in text.splitlines()
    assert "verdict: the design meets the target" in text
    # with b <= 10 the coordination loop tops out at 1.796 1/s: only it falls short
    assert main([*argv[:-3], "--no-measure"]) == 1
    assert "the coordination loop falls short, the path-following loop meets it" in \
        capsys.readouterr().out


def test_the_help_names_the_search_the_library_runs():
    from cpfkit.cli import design as cli
    from cpfkit.coordination.design import SEED_PEAKS
    from cpfkit.symbolic.path_design import LOCAL_STARTS, SAMPLE_POINTS

    text = " ".join(cli.DESCRIPTION.split())
    assert f"from {SEED_PEAKS} points of a grid of (a, b)" in text
    assert f"the {LOCAL_STARTS} fastest points of a {SAMPLE_POINTS}-point Sobol sample" in text


UNREACHABLE = """
[leader]
speed = 0.1
[graph]
edges = [[1, 2], [2, 1]]
[[robots]]
path = { type = "circle", center = [0.0, 0.0], radius = 2.0 }
initial = { x = 0.0, y = -5.0, psi = 0.0, v = 0.2 }
[[robots]]
path = { type = "circle", center = [0.0, 0.0], radius = 3.0 }
initial = { x = 0.0, y = -5.0, psi = 0.0, v = 0.2 }
[[robots]]
path = { type = "circle", center = [0.0, 0.0], radius = 4.0 }
initial = { x = 0.0, y = -5.0, psi = 0.0, v = 0.2 }
[simulation]
dt = 0.01
duration = 10.0
"""


@pytest.mark.parametrize("argv, fragment", [
    (["--target-rate", "0"], "--target-rate must be finite and > 0 [1/s], got 0.0"),
    (["--target-rate", "-1"], "--target-rate must be finite and > 0"),
    (["--target-rate", "nan"], "--target-rate must be finite and > 0"),
    (["--target-rate", "inf"], "--target-rate must be finite and > 0"),
    (["--a-max", "0"], "--a-max must be finite and > 0"),
    (["--b-max", "-2"], "--b-max must be finite and > 0"),
    (["--k-min", "3", "--k-max", "2"], "--k-min must be <= --k-max"),
    (["--k2-max", "2"], "--k2-max must be in [1e-06, 1]"),
    (["--eps0", "0.5:0.1"], "--eps0 must be a range LO:HI"),
    (["--eps0", "wide"], "--eps0 must be a number E or a range LO:HI [m], got 'wide'"),
    (["--torque-max", "0.01"], "--torque-max 0.01 excludes every admissible gain"),
    (["--force-max", "0"], "--force-max must be finite and > 0"),
    (["--scenario", "UNREACHABLE"], "no globally reachable vertex"),
])
def test_bad_input_exits_2_with_one_line(argv, fragment, tmp_path, capsys):
    if "UNREACHABLE" in argv:
        path = tmp_path / "unreachable.toml"
        path.write_text(UNREACHABLE)
        argv = [str(path) if a == "UNREACHABLE" else a for a in argv]
    out = tmp_path / "designed.toml"
    assert main(["design", *argv, "--no-measure", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert fragment in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert not out.exists() and list(tmp_path.iterdir()) in ([], [tmp_path / "unreachable.toml"])


def test_no_rate_explains_why(tmp_path, capsys):
    path = tmp_path / "unreachable.toml"
    path.write_text(UNREACHABLE)
    assert main(["design", "--scenario", str(path), "--no-measure"]) == 2
    err = capsys.readouterr().err
    assert "0 is a repeated eigenvalue of L" in err and "no rate exists" in err


def test_an_existing_out_needs_force(tmp_path, capsys):
    out = tmp_path / "designed.toml"
    out.write_text("mine")
    assert main(["design", "--no-measure", "--out", str(out)]) == 2
    assert "exists; pass --force" in capsys.readouterr().err
    assert out.read_text() == "mine"
    assert main(["design", "--no-measure", "--out", str(out), "--force"]) == 0
    assert load_scenario(out).coordination.a > 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["designed.toml"]  # no temp left


def test_out_must_be_toml(tmp_path, capsys):
    assert main(["design", "--no-measure", "--out", str(tmp_path / "x.json")]) == 2
    assert "--out must end in .toml" in capsys.readouterr().err


def test_the_readme_example_prints_what_the_readme_shows(tmp_path, monkeypatch, capsys):
    import re
    import shlex
    from pathlib import Path

    readme = (Path(__file__).parents[1] / "README.md").read_text()
    section = readme.split("## Design: gains for a convergence rate", 1)[1]
    command, transcript = re.findall(r"```(?:sh)?\n(.*?)```", section, flags=re.S)[:2]
    argv = shlex.split(command.strip())
    assert argv[:2] == [".venv/bin/cpfkit", "design"]
    monkeypatch.chdir(tmp_path)
    assert main(argv[1:]) == 0
    printed = capsys.readouterr().out
    for line in transcript.splitlines():
        if line.strip().startswith(("a = ", "k1 = ", "local rate", "path following, robot",
                                    "coordination  ", "verdict")):
            assert line in printed.splitlines(), line
    assert (tmp_path / "designed.toml").is_file()


def test_the_cli_defaults_are_the_librarys():
    from cpfkit.cli import design as cli
    from cpfkit.coordination import design as coordination
    from cpfkit.symbolic import path_design

    assert (cli.DEFAULT_A_MAX, cli.DEFAULT_B_MAX) == (coordination.DEFAULT_A_MAX,
                                                      coordination.DEFAULT_B_MAX)
    assert (cli.DEFAULT_K_MIN, cli.DEFAULT_K_MAX) == (path_design.DEFAULT_K_MIN,
                                                      path_design.DEFAULT_K_MAX)


def test_a_run_that_reaches_v_0_is_warned_of(capsys):
    from pathlib import Path

    scenario = Path(__file__).parents[1] / "examples" / "figure_eight.toml"
    assert main(["design", "--scenario", str(scenario), "--format", "json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert any("reaches v = 0" in w for w in data["warnings"])
    assert any("curve" in r["note"] for r in data["measured"]["rows"])


def test_one_robot_designs_its_path_following_alone(tmp_path, capsys):
    one = UNREACHABLE.split("[[robots]]")
    text = one[0].replace("edges = [[1, 2], [2, 1]]", "edges = []") + "[[robots]]" + one[1] + \
        "[simulation]\ndt = 0.01\nduration = 10.0\n"
    path = tmp_path / "one.toml"
    path.write_text(text)
    assert main(["design", "--scenario", str(path), "--no-measure"]) == 0
    assert "no link: the rate is a" in capsys.readouterr().out
