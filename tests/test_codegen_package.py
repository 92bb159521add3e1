"""The generated package built as a user would: make, cmake, FE traps, sanitizers."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from cpfkit.codegen.package import generate_package, write_package
from cpfkit.reports.trajectory import trajectory_columns
from cpfkit.simulation.scenario import default_scenario, parse_scenario
from cpfkit.simulation.simulate import simulate

STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]
SOURCES = ["cpf_gen.c", "cpf.c", "cpf_scenario.c", "main.c"]

#: Edge cases at t = 0: robot 1 at rest on its line (v = 0, y_e = 0, psi_e = sigma = 0),
#: robot 2 on a cw circle 20 m away, heading away from it, robot 3 at rest exactly on
#: its circle. (Much farther from a circle, s_dot ~ k3 x_e turns the frame at
#: ~ k3 |x_e| / R rad/s and a fixed step of 0.01 s is unstable: see the README.)
EDGE_TOML = {
    "leader": {"speed": 0.5},
    "graph": {"edges": [[1, 2], [2, 3], [3, 1], [1, 3]]},
    "robots": [
        {"path": {"type": "line", "point": [0.0, 0.0], "heading": 0.0},
         "initial": {"x": 0.0, "y": 0.0, "psi": 0.0, "v": 0.0}},
        {"path": {"type": "circle", "center": [0.0, 0.0], "radius": 3.0, "direction": "cw"},
         "initial": {"x": 0.0, "y": -20.0, "psi": 3.0, "v": 1.0}},
        {"path": {"type": "circle", "center": [1.0, 2.0], "radius": 4.0, "start_angle": 0.0},
         "initial": {"x": 5.0, "y": 2.0, "psi": 1.5707963267948966, "v": 0.0}},
    ],
    "simulation": {"dt": 0.01, "duration": 20.0},
}


@pytest.fixture(scope="module")
def package_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("pkg")
    write_package(generate_package(default_scenario().with_time(duration=50.0).fleet_data()), d)
    return d


def _copy(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def _read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    text = path.read_text()
    header = text.splitlines()[0].split(",")
    return header, np.loadtxt(path, delimiter=",", skiprows=1)


def test_make_from_a_clean_directory(package_dir, tmp_path):
    d = _copy(package_dir, tmp_path / "make")
    subprocess.run(["make"], cwd=d, check=True, capture_output=True)
    subprocess.run(["./cpf_example", "out.csv"], cwd=d, check=True, capture_output=True)
    header, data = _read_csv(d / "out.csv")
    assert header == trajectory_columns(3)
    assert data.shape == (5001, 40)


def test_cmake_from_a_clean_directory(package_dir, tmp_path):
    d = _copy(package_dir, tmp_path / "src")
    build = tmp_path / "build"
    subprocess.run(["cmake", "-S", str(d), "-B", str(build)], check=True, capture_output=True)
    subprocess.run(["cmake", "--build", str(build)], check=True, capture_output=True)
    run = subprocess.run([str(build / "cpf_example")], check=True, capture_output=True,
                         text=True)
    assert run.stdout.splitlines()[0].split(",") == trajectory_columns(3)
    assert len(run.stdout.splitlines()) == 5002


def test_example_main_equals_the_c_backend(package_dir, tmp_path):
    """main.c and simulate(backend="c") run the same code: identical CSV numbers."""
    d = _copy(package_dir, tmp_path / "same")
    subprocess.run(["make"], cwd=d, check=True, capture_output=True)
    subprocess.run(["./cpf_example", "out.csv"], cwd=d, check=True, capture_output=True)
    _, data = _read_csv(d / "out.csv")
    result = simulate(default_scenario().with_time(duration=50.0), backend="c",
                      cache=tmp_path / "cache")
    np.testing.assert_array_equal(data, result.table()[1])


def _build_and_run(d: Path, flags: list[str], out: str = "out.csv"
                   ) -> subprocess.CompletedProcess[str]:
    subprocess.run(["gcc", *STRICT, *flags, "-o", "example", *SOURCES, "-lm"], cwd=d,
                   check=True, capture_output=True)
    return subprocess.run(["./example", out], cwd=d, capture_output=True, text=True)


@pytest.mark.parametrize("precision", ["double", "float"])
@pytest.mark.parametrize("which", ["default", "edge"])
def test_example_raises_no_trapped_fp_exception(tmp_path, precision, which):
    scenario = (default_scenario() if which == "default"
                else parse_scenario(EDGE_TOML, name="edge"))
    write_package(generate_package(scenario.fleet_data(), precision), tmp_path)
    run = _build_and_run(tmp_path, ["-O2", "-D_GNU_SOURCE", "-DCPF_TRAP_FE"])
    assert run.returncode == 0, run.stderr  # SIGFPE would give -8
    _, data = _read_csv(tmp_path / "out.csv")
    assert data.shape[0] == scenario.steps + 1
    assert np.all(np.isfinite(data))


def test_sanitizers_report_nothing(tmp_path):
    write_package(generate_package(parse_scenario(EDGE_TOML, name="edge")
                                   .with_time(duration=2.0).fleet_data()), tmp_path)
    run = _build_and_run(tmp_path, ["-O1", "-g", "-fno-omit-frame-pointer",
                                    "-fsanitize=address,undefined",
                                    "-fno-sanitize-recover=all"])
    assert run.returncode == 0, run.stderr
    assert "runtime error" not in run.stderr and "Sanitizer" not in run.stderr, run.stderr
    assert run.stderr == ""


def test_float_package_builds_with_make_and_promotion_warnings(tmp_path):
    write_package(generate_package(default_scenario().with_time(duration=1.0).fleet_data(),
                                   "float"), tmp_path)
    flags = " ".join([*STRICT, "-O2", "-Wdouble-promotion", "-Wfloat-conversion"])
    subprocess.run(["make", f"CFLAGS={flags}"], cwd=tmp_path, check=True, capture_output=True)
    run = subprocess.run(["./cpf_example"], cwd=tmp_path, check=True, capture_output=True,
                         text=True)
    assert len(run.stdout.splitlines()) == 102
