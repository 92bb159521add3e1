"""Campaigns on the batched kernels: the same outcomes as the scalar C, runs independent of
lanes, workers and batches, the kernel named in the summary, and the replay reproducing a run.

Agreement of the continuous columns is relative to max(|value|, 1): the errors, peaks and
V2 rises in units of its slack are O(1) quantities integrated down to rounding, whose last
bits libmvec moves by about 1e-15 of that scale.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from cpfkit.cli import montecarlo as cli_montecarlo
from cpfkit.cli.main import main
from cpfkit.codegen.batch import load_batch_library
from cpfkit.simulation import campaign
from cpfkit.simulation.campaign import kernel_of, replay_run, run_batch, run_campaign
from cpfkit.simulation.scenario import default_scenario, load_scenario

RUNS = 200
OUTCOME_COLUMNS = ("outcome", "converged", "crossings", "wraps", "v2_monotone", "v_monotone",
                   "reachable", "condition17")
CONTINUOUS = ("settling_time", "stop_time", "peak_F", "peak_N", "v2_max_rise", "final_error")

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.fixture(scope="module")
def campaigns(build_cache):
    scenario = default_scenario()
    batch = load_batch_library(cache=str(build_cache))
    out = {}
    for kernel in ("scalar", *batch.kernels()):
        out[kernel] = run_campaign(scenario, RUNS, 11, engine="loop", kernel=kernel,
                                   cache=build_cache)
    return out


def _strip(record):
    return dataclasses.replace(record, wall_time=0.0)


def test_the_generic_kernel_gives_the_scalar_records_bit_for_bit(campaigns):
    scalar, generic = campaigns["scalar"], campaigns["generic"]
    assert generic.kernel == "generic"
    assert [_strip(r) for r in generic.records] == [_strip(r) for r in scalar.records]


@pytest.mark.parametrize("kernel", ["avx2", "avx512"])
def test_the_vector_kernels_give_the_same_outcomes(campaigns, kernel):
    if kernel not in campaigns:
        pytest.skip(f"this CPU does not run the {kernel} kernel")
    scalar, vector = campaigns["scalar"], campaigns[kernel]
    assert vector.kernel == kernel and vector.runs == RUNS
    worst = 0.0
    for a, b in zip(scalar.records, vector.records, strict=True):
        assert [getattr(a, c) for c in OUTCOME_COLUMNS] == [getattr(b, c)
                                                             for c in OUTCOME_COLUMNS]
        for column in CONTINUOUS:
            x, y = getattr(a, column), getattr(b, column)
            assert (x is None) == (y is None), (a.run, column)
            if x is not None:
                worst = max(worst, abs(x - y) / max(abs(x), 1.0))
    assert worst < 1e-12


def test_a_runs_numbers_do_not_depend_on_its_batch(build_cache):
    scenario = default_scenario()
    kernel = kernel_of(scenario, "auto", str(build_cache))
    whole = run_batch(scenario, 3, range(12), str(build_cache), kernel)
    parts = (run_batch(scenario, 3, [5, 1, 9], str(build_cache), kernel)
             + run_batch(scenario, 3, [0], str(build_cache), kernel))
    by_id = {r.run: _strip(r) for _d, r in whole}
    assert all(by_id[r.run] == _strip(r) for _d, r in parts)


def test_links_dropped_per_run_are_run_per_lane(build_cache):
    scenario = load_scenario(EXAMPLES / "near_starts.toml")
    assert scenario.campaign.link_drop > 0
    scalar = run_batch(scenario, 5, range(16), str(build_cache), "scalar")
    generic = run_batch(scenario, 5, range(16), str(build_cache), "generic")
    assert any(d.dropped for d, _r in scalar)  # some runs lost links, and differ in lanes
    assert [_strip(r) for _d, r in generic] == [_strip(r) for _d, r in scalar]


def test_the_replay_reproduces_a_run_with_its_kernel(build_cache):
    scenario = default_scenario()
    kernel = kernel_of(scenario, "auto", str(build_cache))
    (_draw, record), = run_batch(scenario, 7, [4], str(build_cache), kernel)
    again = replay_run(scenario, 7, 4, build_cache, kernel=kernel)[1]
    assert _strip(again) == _strip(record)


def test_runs_whose_speeds_reverse_match_the_scalar_records(build_cache):
    """Condition (17) violated: the speeds end far from their start, of the other sign.
    Sample 0 must stay the start (the kernel advances its own copy), or the crossings and
    the first step's V2 rise are counted from the final state."""
    scenario = load_scenario(EXAMPLES / "violates17.toml")
    scalar = run_batch(scenario, 2, range(4), str(build_cache), "scalar")
    generic = run_batch(scenario, 2, range(4), str(build_cache), "generic")
    assert all(r.crossings > 100 for _d, r in scalar)
    assert [_strip(r) for _d, r in generic] == [_strip(r) for _d, r in scalar]
    _draw, _record, trajectory = replay_run(scenario, 2, 0, build_cache, kernel="generic")
    start = replay_run(scenario, 2, 0, build_cache, kernel="scalar")[2].states[0]
    np.testing.assert_array_equal(trajectory.states[0], start)
    assert not np.array_equal(trajectory.states[0], trajectory.states[-1])


def test_runs_that_diverge_are_recorded_alike(build_cache):
    """Condition (17) violated with a coarse step: some runs leave the floats, some at the
    first sample of a chunk (which the scalar path once could not judge)."""
    base = load_scenario(EXAMPLES / "violates17.toml").with_time(dt=0.6, duration=60.0)
    scenario = dataclasses.replace(base, campaign=dataclasses.replace(
        base.campaign, speed_sign="both"))
    scalar = run_batch(scenario, 9, range(24), str(build_cache), "scalar")
    generic = run_batch(scenario, 9, range(24), str(build_cache), "generic")
    assert sum(r.outcome == "diverged" for _d, r in scalar) >= 3
    assert [_strip(r) for _d, r in generic] == [_strip(r) for _d, r in scalar]


def test_auto_is_scalar_for_curves_and_a_lacking_kernel_is_refused(build_cache):
    curves = load_scenario(EXAMPLES / "figure_eight.toml")
    assert kernel_of(curves, "auto", str(build_cache)) == "scalar"
    with pytest.raises(campaign.CampaignError, match="has no vector form"):
        kernel_of(curves, "avx2", str(build_cache))
    with pytest.raises(campaign.CampaignError, match="--kernel must be one of"):
        kernel_of(default_scenario(), "sse", str(build_cache))


def test_a_cluster_of_mixed_machines_runs_the_widest_kernel_they_all_run(build_cache):
    """Each worker reports the kernels its CPU runs: ``auto`` takes the widest of those
    every worker runs, a kernel asked for by name must run everywhere, and a fleet whose
    code has no vector form, or workers with no batched kernel in common, run scalar."""
    scenario = default_scenario()
    workers = {"tcp://10.0.0.1:8786": ("generic", "avx2", "avx512"),
               "tcp://10.0.0.2:8786": ("generic", "avx2"),
               "tcp://10.0.0.3:8786": ("generic", "avx2", "avx512")}
    common = campaign.common_kernels("auto", workers)
    assert common == ("generic", "avx2")
    assert kernel_of(scenario, "auto", str(build_cache), available=common) == "avx2"
    assert kernel_of(scenario, "generic", str(build_cache), available=common) == "generic"
    with pytest.raises(campaign.CampaignError,
                       match=r"--kernel avx512 is not run by every worker "
                             r"\(tcp://10.0.0.2:8786 runs scalar, generic, avx2\)"):
        campaign.common_kernels("avx512", workers)
    assert kernel_of(scenario, "auto", str(build_cache), available=()) == "scalar"
    curves = load_scenario(EXAMPLES / "figure_eight.toml")
    assert kernel_of(curves, "auto", str(build_cache), available=common) == "scalar"


def test_a_dask_campaign_asks_its_workers_for_their_kernels(build_cache):
    """On a LocalCluster (the workers on this CPU), ``auto`` is this CPU's widest kernel,
    chosen from the workers' own reports, and the records are the loop's."""
    scenario = default_scenario()
    batch = load_batch_library(cache=str(build_cache))
    dask = run_campaign(scenario, 16, 3, workers=1, kernel="auto", cache=build_cache)
    loop = run_campaign(scenario, 16, 3, engine="loop", kernel="auto", cache=build_cache)
    assert dask.kernel == loop.kernel == batch.best()
    assert [_strip(r) for r in dask.records] == [_strip(r) for r in loop.records]


def test_the_cli_choices_are_the_librarys():
    assert cli_montecarlo.KERNEL_CHOICES == campaign.KERNEL_CHOICES


def test_the_summary_names_the_kernel(tmp_path, capsys, monkeypatch, build_cache):
    monkeypatch.setenv("CPFKIT_CACHE_DIR", str(build_cache))
    out = tmp_path / "mc"
    code = main(["montecarlo", "--runs", "24", "--seed", "1", "--workers", "1", "--out",
                 str(out), "--kernel", "generic", "--format", "json"])
    assert code in (0, 1)
    summary = json.loads(capsys.readouterr().out)
    assert summary["timing"]["kernel"] == "generic"
    assert json.loads((out / "summary.json").read_text())["timing"]["kernel"] == "generic"
    assert np.isfinite(summary["timing"]["wall_time_s"])
