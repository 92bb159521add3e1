"""``cpfkit codegen`` and ``cpfkit simulate``: in-process and one real subprocess."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from cpfkit.cli.main import main
from cpfkit.reports.trajectory import trajectory_columns

SCENARIO = """\
[leader]
speed = 0.5
[graph]
edges = []
[[robots]]
path = { type = "line", point = [0.0, 0.0], heading = 0.0 }
initial = { x = 0.0, y = 0.5, psi = 0.0, v = -0.4 }
[simulation]
dt = 0.01
duration = 2.0
"""

EXPECTED_CSV_HEADER = ("t,x_1,y_1,psi_1,v_1,r_1,s_1,tau_1,xi_1,xe_1,ye_1,psie_1,F_1,N_1,"
                       "x_2,y_2,psi_2,v_2,r_2,s_2,tau_2,xi_2,xe_2,ye_2,psie_2,F_2,N_2,"
                       "x_3,y_3,psi_3,v_3,r_3,s_3,tau_3,xi_3,xe_3,ye_3,psie_3,F_3,N_3")


@pytest.fixture(autouse=True)
def _shared_build_cache(monkeypatch, build_cache):
    """The CLI builds into the session's cache (it reads CPFKIT_CACHE_DIR)."""
    monkeypatch.setenv("CPFKIT_CACHE_DIR", str(build_cache))


def _leftovers(parent):
    return [p.name for p in parent.iterdir() if p.name.startswith(".")]


def test_codegen_writes_the_package(tmp_path, capsys):
    out = tmp_path / "pkg"
    assert main(["codegen", "--out", str(out)]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(["CMakeLists.txt", "Makefile", "cpf.c", "cpf.h", "cpf_config.h",
                            "cpf_gen.c", "cpf_gen.h", "cpf_scenario.c", "cpf_scenario.h",
                            "main.c"])
    assert "wrote 10 files" in capsys.readouterr().out
    assert "typedef double cpf_real;" in (out / "cpf_config.h").read_text()


def test_codegen_float_json_report(tmp_path, capsys):
    out = tmp_path / "pkg"
    assert main(["codegen", "--out", str(out), "--precision", "float", "--format", "json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["precision"] == "float" and len(report["input_sha256"]) == 64
    assert "typedef float cpf_real;" in (out / "cpf_config.h").read_text()


def test_codegen_never_overwrites_without_force(tmp_path, capsys):
    out = tmp_path / "pkg"
    out.mkdir()
    (out / "mine.txt").write_text("keep")
    assert main(["codegen", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "cpfkit codegen: error:" in err and "--force" in err and "Traceback" not in err
    assert [p.name for p in out.iterdir()] == ["mine.txt"]
    assert main(["codegen", "--out", str(out), "--force"]) == 0
    assert not (out / "mine.txt").exists() and (out / "cpf_gen.c").exists()
    assert _leftovers(tmp_path) == []


def test_bad_scenario_leaves_nothing(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(SCENARIO.replace("speed = 0.5", "speed = -1"))
    out = tmp_path / "out"
    assert main(["codegen", "--scenario", str(bad), "--out", str(out)]) == 2
    assert "leader.speed must be > 0" in capsys.readouterr().err
    assert main(["simulate", "--scenario", str(bad), "--out", str(out)]) == 2
    assert not out.exists() and _leftovers(tmp_path) == []


def test_simulate_writes_csv_and_json(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["simulate", "--duration", "10", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert "v = 0 crossings: none" in captured.out
    header = (out / "trajectory.csv").read_text().splitlines()[0]
    assert header == EXPECTED_CSV_HEADER == ",".join(trajectory_columns(3))
    data = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)
    assert data.shape == (1001, 40) and data[-1, 0] == pytest.approx(10.0)
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary) >= {"final_errors", "speed_crossings", "wall_time_s"}
    assert summary["backend"] == "c" and summary["steps"] == 1000
    assert len(summary["final_errors"]["y_e"]) == 3


def test_simulate_casadi_backend_and_dt(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["simulate", "--backend", "casadi", "--dt", "0.02", "--duration", "1",
                 "--out", str(out), "--format", "json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["backend"] == "casadi" and summary["steps"] == 50


def test_simulate_reports_speed_crossings_with_exit_1(tmp_path, capsys):
    scenario = tmp_path / "s.toml"
    scenario.write_text(SCENARIO)
    out = tmp_path / "run"
    assert main(["simulate", "--scenario", str(scenario), "--out", str(out)]) == 1
    assert "robot 1 at t =" in capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert [c["robot"] for c in summary["speed_crossings"]] == [1]


def test_simulate_shows_progress_on_long_runs(tmp_path, capsys):
    assert main(["simulate", "--out", str(tmp_path / "run"), "--duration", "200"]) == 0
    err = capsys.readouterr().err
    assert "simulate: 20000/20000 steps (100%)" in err


def test_failed_simulation_leaves_no_partial_files(tmp_path, monkeypatch, capsys):
    from cpfkit.errors import CodegenError

    def broken(*args, **kwargs):
        raise CodegenError("disk full while writing")

    monkeypatch.setattr("cpfkit.reports.trajectory.write_summary_json", broken)
    out = tmp_path / "run"
    assert main(["simulate", "--duration", "1", "--out", str(out)]) == 2
    assert "disk full" in capsys.readouterr().err
    assert not out.exists() and _leftovers(tmp_path) == []


def test_bad_arguments_exit_2(tmp_path):
    assert main(["simulate", "--backend", "fortran", "--out", str(tmp_path)]) == 2
    assert main(["codegen"]) == 2
    assert main(["simulate", "--dt", "0.03", "--out", str(tmp_path / "x")]) == 2


def test_real_subprocess(tmp_path, build_cache):
    env = {**os.environ, "CPFKIT_CACHE_DIR": str(build_cache)}
    run = subprocess.run([sys.executable, "-m", "cpfkit", "simulate", "--duration", "1",
                          "--out", str(tmp_path / "run")], capture_output=True, text=True,
                         env=env)
    assert run.returncode == 0, run.stderr
    assert (tmp_path / "run" / "trajectory.csv").read_text().startswith("t,x_1,")
    run = subprocess.run([sys.executable, "-m", "cpfkit", "codegen", "--out",
                          str(tmp_path / "run")], capture_output=True, text=True, env=env)
    assert run.returncode == 2 and "Traceback" not in run.stderr
    # Byte-identical output from two separate processes.
    for name in ("a", "b"):
        subprocess.run([sys.executable, "-m", "cpfkit", "codegen", "--precision", "float",
                        "--out", str(tmp_path / name)], check=True, capture_output=True, env=env)
    files = sorted(p.name for p in (tmp_path / "a").iterdir())
    assert files == sorted(p.name for p in (tmp_path / "b").iterdir())
    for name in files:
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()
