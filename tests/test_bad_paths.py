"""The CLI's outputs, signals, build cache and arguments: bad ones exit 2 with one clear line.

Each case asserts the exit code, the one-line message (field and value), that no
traceback is shown, and what is left on disk: nothing partial, nothing replaced.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cpfkit.cli import options
from cpfkit.cli.main import EXIT_SIGINT, EXIT_SIGTERM, main
from cpfkit.errors import CpfkitError
from cpfkit.reports.output import OutputExistsError, atomic_directory

EIGEN = ["eigen", "--edges", "1:2,2:1", "-a", "1", "-b", "1"]
#: Each subcommand that writes an output directory, with arguments that make it quick.
WRITERS = {
    "codegen": ["codegen"],
    "simulate": ["simulate", "--duration", "0.2"],
    "run": ["run", "--jobs", "1"],
}


@pytest.fixture(autouse=True)
def _shared_build_cache(monkeypatch, build_cache):
    monkeypatch.setenv("CPFKIT_CACHE_DIR", str(build_cache))


def _one_error_line(capsys, *fields: str) -> str:
    """The error line on stderr: exactly one, naming every field, without a traceback."""
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = [line for line in err.splitlines() if "error:" in line]
    assert len(lines) == 1, err
    for field in fields:
        assert field in lines[0], (field, lines[0])
    return lines[0]


def _tree(root: Path) -> dict[str, bytes | None]:
    """Every path under ``root`` with the content of its files (None for a directory)."""
    return {str(p.relative_to(root)): (None if p.is_dir() else p.read_bytes())
            for p in sorted(root.rglob("*"))}


# --------------------------------------------------------------------------- output directories
@pytest.mark.parametrize("command", sorted(WRITERS))
def test_out_under_a_regular_file_exits_2(tmp_path, capsys, command):
    (tmp_path / "file").write_text("mine")
    out = tmp_path / "file" / "out"
    assert main([*WRITERS[command], "--out", str(out)]) == 2
    _one_error_line(capsys, "--out", str(out), "cannot be created")
    assert _tree(tmp_path) == {"file": b"mine"}


@pytest.mark.parametrize("command", sorted(WRITERS))
def test_out_that_is_a_file_exits_2_and_is_kept(tmp_path, capsys, command):
    out = tmp_path / "out"
    out.write_text("mine")
    assert main([*WRITERS[command], "--out", str(out), "--force"]) == 2
    _one_error_line(capsys, "--out", str(out), "is not a directory")
    assert _tree(tmp_path) == {"out": b"mine"}


@pytest.mark.parametrize("command", sorted(WRITERS))
def test_out_in_a_directory_without_write_permission_exits_2(tmp_path, capsys, monkeypatch,
                                                             command):
    """A read-only parent (simulated: root, which runs the tests, may write anywhere)."""
    import tempfile

    def denied(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(tempfile, "mkdtemp", denied)
    out = tmp_path / "new" / "out"
    assert main([*WRITERS[command], "--out", str(out)]) == 2
    _one_error_line(capsys, "--out", str(out), "cannot be created: Permission denied")
    assert _tree(tmp_path) == {}


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() == 0,
                    reason="root writes into a read-only directory anyway")
def test_out_in_a_read_only_directory_exits_2(tmp_path, capsys):
    parent = tmp_path / "ro"
    parent.mkdir()
    parent.chmod(0o500)
    try:
        out = parent / "out"
        assert main([*WRITERS["simulate"], "--out", str(out)]) == 2
        _one_error_line(capsys, "--out", str(out), "Permission denied")
        assert list(parent.iterdir()) == []
    finally:
        parent.chmod(0o700)


@pytest.mark.parametrize("command", sorted(WRITERS))
def test_non_empty_out_is_not_replaced_without_force(tmp_path, capsys, command):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    assert main([*WRITERS[command], "--out", str(out)]) == 2
    _one_error_line(capsys, "--out", str(out), "--force")
    assert _tree(tmp_path) == {"out": None, "out/keep.txt": b"mine"}


@pytest.mark.parametrize("command", sorted(WRITERS))
def test_bad_input_leaves_no_new_parent_directories(tmp_path, capsys, command):
    out = tmp_path / "new" / "deeper" / "out"
    assert main([*WRITERS[command], "--out", str(out), "--sigma", "paper",
                 "--delta", "0.01"]) == 2
    _one_error_line(capsys, "delta", "sigma")
    assert _tree(tmp_path) == {}


def test_a_failure_inside_the_block_removes_new_parents_and_the_temporary(tmp_path, capsys,
                                                                           monkeypatch):
    import cpfkit.reports.trajectory as trajectory

    def fail(result, path):
        raise CpfkitError(f"summary {path.name!r} cannot be written")

    monkeypatch.setattr(trajectory, "write_summary_json", fail)
    out = tmp_path / "new" / "out"
    assert main(["simulate", "--duration", "0.2", "--out", str(out)]) == 2
    _one_error_line(capsys, "summary.json")
    assert _tree(tmp_path) == {}


def test_out_dot_with_force_leaves_no_temporary_directory(tmp_path, build_cache):
    here = tmp_path / "here"
    here.mkdir()
    (here / "old.txt").write_text("old")
    env = {**os.environ, "CPFKIT_CACHE_DIR": str(build_cache)}
    done = subprocess.run([sys.executable, "-m", "cpfkit", "simulate", "--duration", "0.2",
                           "--out", ".", "--force"], cwd=here, env=env, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["here"]
    assert sorted(p.name for p in here.iterdir()) == ["summary.json", "trajectory.csv"]


def test_a_run_that_finished_first_is_not_replaced(tmp_path, capsys, monkeypatch):
    """Two runs on one --out: the second to finish fails and leaves the first's files."""
    import cpfkit.reports.trajectory as trajectory

    out = tmp_path / "out"
    real = trajectory.write_summary_json

    def other_run_finishes_meanwhile(result, path):
        out.mkdir()
        (out / "other.txt").write_text("the other run")
        real(result, path)

    monkeypatch.setattr(trajectory, "write_summary_json", other_run_finishes_meanwhile)
    assert main(["simulate", "--duration", "0.2", "--out", str(out)]) == 2
    _one_error_line(capsys, "--out", str(out), "another run", "--force")
    assert _tree(tmp_path) == {"out": None, "out/other.txt": b"the other run"}


def test_two_real_processes_on_one_out_one_wins_and_the_other_says_so(tmp_path, build_cache):
    """Two `cpfkit simulate` processes started together on one --out, without --force."""
    out = tmp_path / "out"
    env = {**os.environ, "CPFKIT_CACHE_DIR": str(build_cache)}
    argv = [sys.executable, "-m", "cpfkit", "simulate", "--duration", "2", "--out", str(out)]
    procs = [subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True) for _ in range(2)]
    results = [(p.wait(timeout=300), p.stderr.read()) for p in procs]
    for p in procs:
        p.stdout.close()
        p.stderr.close()
    codes = sorted(code for code, _ in results)
    assert codes == [0, 2], results
    (loser,) = [err for code, err in results if code == 2]
    assert "Traceback" not in loser and len(loser.strip().splitlines()) == 1
    assert str(out) in loser and "--force" in loser
    # the winner's output is whole, and nothing else is left beside it
    assert sorted(q.name for q in out.iterdir()) == ["summary.json", "trajectory.csv"]
    assert sorted(q.name for q in tmp_path.iterdir()) == ["out"]


def test_atomic_directory_refuses_a_target_filled_meanwhile(tmp_path):
    out = tmp_path / "out"
    with pytest.raises(OutputExistsError, match="another run"):
        with atomic_directory(out) as first:
            (first / "a.txt").write_text("first")
            with atomic_directory(out) as second:
                (second / "b.txt").write_text("second")
    assert _tree(tmp_path) == {"out": None, "out/b.txt": b"second"}


@pytest.mark.parametrize("stop", [KeyboardInterrupt, SystemExit])
def test_atomic_directory_removes_its_temporary_on_any_exit(tmp_path, stop):
    with pytest.raises(stop):
        with atomic_directory(tmp_path / "a" / "out") as tmp:
            (tmp / "part.txt").write_text("half")
            raise stop
    assert _tree(tmp_path) == {}


# --------------------------------------------------------------------------- eigen --plot
def test_plot_under_a_regular_file_exits_2(tmp_path, capsys):
    (tmp_path / "file").write_text("mine")
    plot = tmp_path / "file" / "p.png"
    assert main([*EIGEN, "--plot", str(plot)]) == 2
    _one_error_line(capsys, "--plot", str(tmp_path / "file"), "is not a directory")
    assert _tree(tmp_path) == {"file": b"mine"}


@pytest.mark.parametrize("force", [[], ["--force"]])
def test_plot_that_is_a_directory_exits_2(tmp_path, capsys, force):
    plot = tmp_path / "p.png"
    plot.mkdir()
    assert main([*EIGEN, "--plot", str(plot), *force]) == 2
    _one_error_line(capsys, "--plot", str(plot))
    assert _tree(tmp_path) == {"p.png": None}


def test_existing_plot_is_not_replaced_without_force(tmp_path, capsys):
    plot = tmp_path / "p.png"
    plot.write_bytes(b"mine")
    assert main([*EIGEN, "--plot", str(plot)]) == 2
    _one_error_line(capsys, "--plot", str(plot), "--force")
    assert _tree(tmp_path) == {"p.png": b"mine"}


def test_plot_that_cannot_be_saved_exits_2_and_leaves_nothing(tmp_path, capsys, monkeypatch):
    import matplotlib.figure

    def fail(self, *args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", fail)
    plot = tmp_path / "p.png"
    assert main([*EIGEN, "--plot", str(plot)]) == 2
    _one_error_line(capsys, "--plot", str(plot), "Permission denied")
    assert _tree(tmp_path) == {}


# --------------------------------------------------------------------------- arguments
@pytest.mark.parametrize(("argv", "message"), [
    (["verify", "--seed", "-1"], "--seed must be >= 0, got -1"),
    (["verify", "--seed", str(2**32)], f"--seed must be <= {2**32 - 1}, got {2**32}"),
    (["verify", "--samples", "10"], "--samples must be >= 10000, got 10"),
    (["verify", "--samples", str(10**10)], f"--samples must be <= {options.MAX_SAMPLES}"),
    (["verify", "--jobs", "0"], "--jobs must be an integer >= 1, got 0"),
    (["verify", "--jobs", "100000"],
     f"--jobs must be an integer <= {options.MAX_JOBS}, got 100000"),
    (["run", "--jobs", "-3"], "--jobs must be an integer >= 1, got -3"),
    (["run", "--jobs", "100000"], f"--jobs must be an integer <= {options.MAX_JOBS}, got 100000"),
    (["simulate", "--dt", "1e-6", "--duration", "90"],
     "90000000 steps x 3 robots x 14 values x 8 bytes"),
    (["simulate", "--dt", "-0.01"], "simulation.dt"),
    (["simulate", "--duration", "nan"], "simulation.duration"),
])
def test_argument_out_of_range_exits_2(tmp_path, capsys, argv, message):
    out = ["--out", str(tmp_path / "out")] if argv[0] in ("simulate", "run") else []
    assert main([*argv, *out]) == 2
    _one_error_line(capsys, message)
    assert _tree(tmp_path) == {}


def test_a_scenario_too_long_for_the_memory_limit_is_refused_by_run(tmp_path, capsys):
    scenario = tmp_path / "long.toml"
    scenario.write_text("[leader]\nspeed = 0.5\n[graph]\nedges = []\n[[robots]]\n"
                        'path = { type = "line", point = [0.0, 0.0], heading = 0.0 }\n'
                        "initial = { x = 0.0, y = 0.5, psi = 0.0, v = 0.4 }\n"
                        "[simulation]\ndt = 1e-5\nduration = 1000.0\n")
    out = tmp_path / "out"
    assert main(["run", "--jobs", "1", "--scenario", str(scenario), "--out", str(out)]) == 2
    _one_error_line(capsys, "100000000 steps x 1 robots", "GiB")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["long.toml"]


# --------------------------------------------------------------------------- the build cache
def _simulate(tmp_path: Path, cache: Path, *, tmpdir: Path | None = None
              ) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "CPFKIT_CACHE_DIR": str(cache)}
    if tmpdir is not None:
        env["TMPDIR"] = str(tmpdir)
    # In a subprocess: a corrupt library that reached the loader could kill the process.
    return subprocess.run([sys.executable, "-m", "cpfkit", "simulate", "--duration", "0.2",
                           "--out", str(tmp_path / "out")], env=env, capture_output=True,
                          text=True, timeout=300)


def test_a_truncated_cached_library_is_rebuilt(tmp_path, build_cache):
    cache = tmp_path / "cache"
    first = _simulate(tmp_path, cache)
    assert first.returncode == 0, first.stderr
    (library,) = cache.glob("*.so")
    library.write_bytes(library.read_bytes()[:1000])
    (tmp_path / "out" / "summary.json").unlink()
    (tmp_path / "out" / "trajectory.csv").unlink()
    again = _simulate(tmp_path, cache)
    assert again.returncode == 0, again.stderr
    assert "Traceback" not in again.stderr
    assert library.stat().st_size > 1000
    assert not [p for p in cache.iterdir() if p.name.startswith(".")]


def test_an_unwritable_cache_builds_in_a_temporary_directory(tmp_path):
    (tmp_path / "file").write_text("mine")
    tmpdir = tmp_path / "tmp"
    tmpdir.mkdir()
    done = _simulate(tmp_path, tmp_path / "file" / "cache", tmpdir=tmpdir)
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr
    assert list(tmpdir.iterdir()) == []  # the private build directory is removed at exit
    assert (tmp_path / "file").read_text() == "mine"


# --------------------------------------------------------------------------- signals
def _children(pid: int) -> list[int]:
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except OSError:
        return []
    return [int(word) for word in text.split()]


def _descendants(pid: int) -> list[int]:
    """Every process below ``pid``, whichever of its threads started it."""
    import psutil

    try:
        return [p.pid for p in psutil.Process(pid).children(recursive=True)]
    except psutil.Error:
        return []


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state != "Z"


def _wait_until(condition, limit: float = 60.0) -> bool:
    """Poll ``condition`` (no timing is asserted; the limit only keeps a hang from lasting)."""
    end = time.monotonic() + limit
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(0.05)
    return condition()


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs Linux /proc")
@pytest.mark.parametrize(("signum", "code", "name"), [
    (signal.SIGINT, EXIT_SIGINT, "interrupted (SIGINT)"),
    (signal.SIGTERM, EXIT_SIGTERM, "terminated (SIGTERM)"),
])
@pytest.mark.parametrize("command", ["run", "simulate", "montecarlo"])
def test_a_signal_cleans_up_and_exits_with_its_code(tmp_path, build_cache, command, signum,
                                                    code, name):
    work = tmp_path / "work"
    tmpdir = tmp_path / "tmp"
    work.mkdir()
    tmpdir.mkdir()
    out = work / "out"
    argv = {"run": ["run", "--jobs", "2", "--out", str(out)],
            "simulate": ["simulate", "--backend", "casadi", "--duration", "2000", "--out",
                         str(out)],
            "montecarlo": ["montecarlo", "--runs", "100000", "--seed", "0", "--workers", "2",
                           "--out", str(out)]}[command]
    env = {**os.environ, "CPFKIT_CACHE_DIR": str(build_cache), "TMPDIR": str(tmpdir)}
    if command == "montecarlo":  # built here: a compiler's processes must not pass for workers
        from cpfkit.codegen.batch import build_batch_library
        from cpfkit.simulation.c_backend import fleet_library
        from cpfkit.simulation.scenario import default_scenario

        fleet_library(default_scenario().law, cache=build_cache)
        build_batch_library(cache=build_cache)
    process = subprocess.Popen([sys.executable, "-m", "cpfkit", *argv], env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        if command == "run":
            started = ""
            while "claims" not in started:  # the workers have been started
                started = process.stderr.readline()
                assert started, "cpfkit run ended before the claims started"
            assert _wait_until(lambda: bool(_children(process.pid)))
        elif command == "montecarlo":
            assert process.stderr.readline().startswith("cpfkit montecarlo:")
            # the two worker processes (started by the cluster's event-loop thread) are up
            assert _wait_until(lambda: len(_descendants(process.pid)) >= 3)
            assert _wait_until(lambda: bool(list(tmpdir.iterdir())))  # the workers' scratch
        else:
            assert process.stderr.read(1)  # the first progress line: the steps are running
            assert _wait_until(lambda: bool(list(work.iterdir())))
        children = _children(process.pid) + _descendants(process.pid)
        process.send_signal(signum)
        _, err = process.communicate(timeout=120)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert process.returncode == code, err
    assert "Traceback" not in err
    lines = [line for line in err.splitlines() if name in line]
    assert lines == [f"cpfkit {command}: {name}; stopped, temporary files removed, "
                     "nothing written"]
    assert list(work.iterdir()) == []
    assert _wait_until(lambda: not any(_alive(pid) for pid in children)), children
    assert _wait_until(lambda: list(tmpdir.iterdir()) == []), list(tmpdir.iterdir())
