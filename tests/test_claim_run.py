"""Claims checked in worker processes give the results of the serial run, in order."""

from __future__ import annotations

import multiprocessing
import subprocess
import sys

import pytest

from cpfkit.cli.main import main
from cpfkit.symbolic.control_law import PathFollowingLaw
from cpfkit.verification import registry
from cpfkit.verification.registry import CLAIMS, ClaimError, ClaimRun, VerifyContext, run_claims

#: Cheap claims of both modules, requested out of registration order.
SOME = ["S1", "C3", "P1", "K1", "C1"]


def _comparable(results):
    return [(r.id, r.equation, r.method, r.passed, r.detail) for r in results]


def test_workers_give_the_serial_results_in_the_requested_order():
    serial = run_claims(SOME, jobs=1)
    parallel = run_claims(SOME, jobs=2)
    assert [r.id for r in parallel] == SOME
    assert _comparable(parallel) == _comparable(serial)
    assert not multiprocessing.active_children()


def test_sharing_claims_run_in_one_task_longest_first():
    run_claims(["S1"])  # registers every claim
    assert CLAIMS["V2"].shares == "V1"
    tasks = registry._groups(["S1", "V2", "N1", "V1"])
    assert ("V1", "V2") in tasks
    costs = [sum(CLAIMS[c].cost for c in task) for task in tasks]
    assert costs == sorted(costs, reverse=True)  # the heaviest task starts first
    assert tasks[0] == ("N1",) and costs[0] > costs[1]
    assert sorted(c for t in tasks for c in t) == ["N1", "S1", "V1", "V2"]
    # V2 alone computes V1's residuals itself: it is its own task.
    assert registry._groups(["V2"]) == [("V2",)]


def test_a_context_that_cannot_cross_processes_is_checked_here():
    class LocalMutant(PathFollowingLaw):  # not importable from a worker
        def s_dot(self, x_e, psi_e, v, gains, ops):
            return super().s_dot(x_e, psi_e, v, gains, ops) + v / 100

    with ClaimRun(["S1"], VerifyContext(law=LocalMutant()), jobs=2) as claims:
        assert claims._pool is None
        (result,) = claims.results()
    assert not result.passed


def test_leaving_early_ends_every_worker():
    for _ in range(4):  # the workers are reaped every time, not by luck of timing
        with pytest.raises(KeyError), ClaimRun(SOME, jobs=2) as claims:
            assert claims.in_background
            raise KeyError("interrupted")
        assert not multiprocessing.active_children()


def test_results_need_the_with_block_and_jobs_are_checked():
    with pytest.raises(ClaimError, match=r"inside its with block"):
        ClaimRun(["S1"], jobs=1).results()
    with pytest.raises(ClaimError, match=r"^jobs must be an integer >= 1, got 0$"):
        ClaimRun(["S1"], jobs=0)
    with pytest.raises(ClaimError, match=r"got Q7$"), ClaimRun(["Q7"], jobs=2):
        pass
    assert not multiprocessing.active_children()


class _Clock:
    """A perf_counter that advances by one second per reading."""

    def __init__(self) -> None:
        self.now = 0.0

    def perf_counter(self) -> float:
        self.now += 1.0
        return self.now


def test_in_this_process_the_claims_time_starts_when_they_do(monkeypatch):
    clock = _Clock()
    monkeypatch.setattr(registry, "time", clock)
    with ClaimRun(["S1", "C3"], jobs=1) as claims:
        assert not claims.in_background and claims.seconds is None
        clock.now += 100.0  # the caller works for a while before asking for the results
        results = claims.results()
    # readings: entry, start of results, S1 start/end, C3 start/end, end of results
    assert [r.seconds for r in results] == [1.0, 1.0]
    assert claims.seconds == 5.0


def test_verify_takes_jobs(capsys):
    assert main(["verify", "--claim", "S1", "C3", "--jobs", "2"]) == 0
    assert "2 of 2 claims hold" in capsys.readouterr().out
    assert main(["verify", "--claim", "S1", "--jobs", "0"]) == 2
    assert "jobs must be an integer >= 1, got 0" in capsys.readouterr().err


def test_a_script_without_a_main_guard_gets_a_clear_error_not_a_hang(tmp_path):
    script = tmp_path / "unguarded.py"
    script.write_text("from cpfkit.verification.registry import run_claims\n"
                      "run_claims(['S1', 'C3'], jobs=2)\n")
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          timeout=120, check=False)
    assert done.returncode == 1
    assert done.stderr.strip().splitlines()[-1].startswith(
        "cpfkit.verification.registry.ClaimError: the worker processes that check the claims "
        "ended before their work was done")
    assert 'under `if __name__ == "__main__":`' in done.stderr
