"""``cpfkit eigen``: in-process through ``main([...])`` and once as a real subprocess."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from cpfkit.cli.main import main

PAPER = ["--laplacian", "[[1,-1,0],[0,1,-1],[-1,0,1]]"]


def run(capsys, *argv):
    code = main(["eigen", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_paper_example_exits_0_with_a_table(capsys):
    code, out, err = run(capsys, *PAPER, "-a", "2", "-b", "1", "--exact", "--link-failures")
    assert code == 0 and err == ""
    lines = [" ".join(line.split()) for line in out.splitlines()]
    assert "b_max (largest b for a = 2) 8" in lines
    assert "exact verdict Hurwitz" in lines
    assert lines[-1].startswith("verdict: coordinated")


def test_json_output(capsys):
    code, out, _ = run(capsys, "--edges", "1:2,2:3,3:1", "-a", "2", "-b", "1", "--format", "json")
    data = json.loads(out)
    assert code == 0 and data["n"] == 3 and data["b_max"] == pytest.approx(8.0)
    assert data["globally_reachable"] == [1, 2, 3] and data["condition17"]["holds"] is True
    code, out, _ = run(capsys, "--edges", "2:1,3:1", "-a", "2", "-b", "1", "--format", "json")
    assert json.loads(out)["b_max"] == "inf"


def test_markdown_output(capsys):
    code, out, _ = run(capsys, "--edges", "1:2,2:1", "-a", "1", "-b", "1", "--format", "markdown")
    assert code == 0 and out.startswith("## cpfkit eigen: 2 vehicles")


@pytest.mark.parametrize(("argv", "text"), [
    (["--edges", "1:2,1:3", "-a", "2", "-b", "1"], "no globally reachable vertex"),
    (["--edges", "1:2,2:3,3:1", "-a", "1", "-b", "3"], "(17) fails"),
    (["--edges", "1:2,2:3,3:1", "-a", "1", "-b", "2", "--exact"], "NOT coordinated"),
])
def test_failing_conditions_exit_1(capsys, argv, text):
    code, out, _ = run(capsys, *argv)
    assert code == 1 and text in out


def test_radii_are_accepted(capsys):
    code, out, _ = run(capsys, *PAPER, "-a", "2", "-b", "1", "--radii", "2,3,4")
    assert code == 0 and "-0.5 + 0.866025j" in out


@pytest.mark.parametrize(("argv", "message"), [
    (["--edges", "1:2,2:x", "-a", "2", "-b", "1"],
     "--edges item 2 '2:x': vehicle labels must be integers >= 1, got 'x'"),
    (["--edges", "1:1", "-a", "2", "-b", "1"], "self-loop"),
    (["--laplacian", "[[1,-1],[0,1]]", "-a", "2", "-b", "1"], "row 2 must sum to 0"),
    (["--laplacian", "[[1,-1,0],[0,1,-1]]", "-a", "2", "-b", "1"], "must be a square matrix"),
    (["--laplacian", "[[1,-1],[0", "-a", "2", "-b", "1"], "is not a JSON matrix"),
    (["--edges", "1:2", "-a", "x", "-b", "1"], "gains.a must be a finite real number, got 'x'"),
    (["--edges", "1:2", "-a", "2", "-b", "0"], "gains.b must be > 0, got 0"),
    (["--edges", "1:2", "-a", "2", "-b", "inf"], "gains.b must be finite"),
    (["--edges", "1:2", "-a", "2", "-b", "1", "--radii", "1"],
     "radii must give one radius per vehicle (2), got 1"),
    (["--graph", "missing.json", "-a", "2", "-b", "1"], "does not exist"),
    (["--edges", "1:2", "-a", "2", "-b", "1", "--plot", "x.jpg"], "--plot must end in .png"),
    (["--edges", "1:2", "-a", "2", "-b", "1", "--plot", "/no/such/dir/x.png"],
     "--plot directory '/no/such/dir' does not exist"),
])
def test_bad_input_exits_2_without_traceback(capsys, argv, message):
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == ""
    assert err.startswith("cpfkit eigen: error: ") and message in err
    assert "Traceback" not in err


@pytest.mark.parametrize("argv", [
    ["-a", "2", "-b", "1"],                                        # no graph
    ["--edges", "1:2", "--graph", "g.json", "-a", "2", "-b", "1"],  # two graphs
    ["--edges", "1:2", "-a", "2"],                                 # no b
    ["--edges", "1:2", "-a", "2", "-b", "1", "--format", "xml"],
])
def test_usage_errors_exit_2(capsys, argv):
    code, _, err = run(capsys, *argv)
    assert code == 2 and "usage: cpfkit eigen" in err


def test_help_states_usage_and_conventions(capsys):
    code, out, _ = run(capsys, "--help")
    assert code == 0
    assert ('cpfkit eigen (--edges "1:2,2:3,3:1" | --laplacian "[[1,-1,0],[0,1,-1],[-1,0,1]]" '
            "| --graph FILE) -a A -b B") in out
    assert "vehicle i receives" in out and "self-loops [i, i] are rejected" in out


def test_graph_files(capsys, tmp_path):
    j = tmp_path / "g.json"
    j.write_text('{"edges": [[1, 2], [2, 3], [3, 1]]}')
    t = tmp_path / "g.toml"
    t.write_text("laplacian = [[1, -1, 0], [0, 1, -1], [-1, 0, 1]]\n")
    outputs = []
    for path in (j, t):
        code, out, _ = run(capsys, "--graph", str(path), "-a", "2", "-b", "1", "--format", "json")
        assert code == 0
        outputs.append(json.loads(out))
    assert outputs[0] == outputs[1]


def test_plot_is_written_and_never_overwritten_without_force(capsys, tmp_path):
    target = tmp_path / "eig.png"
    argv = [*PAPER, "-a", "2", "-b", "1", "--plot", str(target)]
    assert run(capsys, *argv)[0] == 0
    assert target.read_bytes().startswith(b"\x89PNG")
    target.write_bytes(b"keep me")
    code, out, err = run(capsys, *argv)
    assert code == 2 and "exists; pass --force to overwrite it" in err and out == ""
    assert target.read_bytes() == b"keep me"
    assert run(capsys, *argv, "--force")[0] == 0
    assert target.read_bytes().startswith(b"\x89PNG")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["eig.png"]


def test_failed_plot_leaves_no_partial_file(capsys, tmp_path, monkeypatch):
    import cpfkit.reports.eigen_plot as eigen_plot

    class Broken:
        def savefig(self, path, format=None):
            with open(path, "wb") as fh:
                fh.write(b"partial")
            raise RuntimeError("disk full")

    class Plot:
        figure = Broken()

    monkeypatch.setattr(eigen_plot, "plot_eigen_report", lambda report: Plot())
    with pytest.raises(RuntimeError, match="disk full"):
        main(["eigen", *PAPER, "-a", "2", "-b", "1", "--plot", str(tmp_path / "x.png")])
    assert list(tmp_path.iterdir()) == []


def test_real_subprocess():
    proc = subprocess.run(
        [sys.executable, "-m", "cpfkit.cli.main", "eigen", *PAPER, "-a", "2", "-b", "1",
         "--format", "json", "--exact"],
        capture_output=True, text=True, check=False, timeout=120)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert data["exact_certificate"]["hurwitz"] is True
    assert data["spectral_abscissa"] == pytest.approx(-0.5)
    bad = subprocess.run(
        [sys.executable, "-m", "cpfkit.cli.main", "eigen", "--edges", "1:2,2:x", "-a", "2",
         "-b", "1"], capture_output=True, text=True, check=False, timeout=120)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr


def test_target_rate_gives_the_range_of_b(capsys):
    """C5 in the report: the guaranteed rate, and the b that meet a target alpha."""
    argv = ["eigen", "--edges", "1:2,2:3,3:1", "-a", "2", "-b", "1"]
    assert main([*argv, "--target-rate", "0.25", "--format", "json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["guaranteed_rate"] == pytest.approx(0.5)
    lo, hi = data["rate"]["b_interval"]
    assert (lo, hi) == (pytest.approx(0.3135083269), pytest.approx(4.1864916731))
    assert main([*argv, "--target-rate", "1.5"]) == 0  # coordinated, but not that fast
    text = capsys.readouterr().out
    assert "b for rate 1.5 with a = 2 (C5)" in text and "needs a > 2 alpha = 3" in text
    assert main(argv) == 0
    assert "b for rate" not in capsys.readouterr().out
