"""The Monte Carlo campaign: draws, the per-run checks, the Dask engine, the replay and the CLI."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import psutil
import pytest

from cpfkit.cli.main import main
from cpfkit.codegen.binding import load_library
from cpfkit.codegen.build import build_library
from cpfkit.errors import ScenarioError
from cpfkit.reports.campaign import runs_csv
from cpfkit.simulation.campaign import run_campaign, worst_order
from cpfkit.simulation.campaign_spec import CampaignSpec
from cpfkit.simulation.montecarlo import draw_run, run_scenario
from cpfkit.simulation.run_check import (
    FAILURES,
    check_run,
    judged_steps,
    psi_e_wraps,
)
from cpfkit.simulation.scenario import default_scenario, parse_scenario
from cpfkit.simulation.simulate import simulate
from tests.test_bad_inputs import BASE
from tests.test_claims import TargetOffset, WrongTorque  # N with +k4 (r - phi); s_dot + v/100

#: Starts close to the paths, on the virtual target, without yaw rate: most runs keep the sign
#: of their speed, so that convergence is judged (on the default ranges nearly every start
#: makes some v cross 0).
GENTLE = CampaignSpec(distance=1.0, abscissa=(0.0, 0.0), yaw_rate=(0.0, 0.0), hold=10.0)


def _gentle(duration: float = 60.0, **spec: object):
    return replace(default_scenario().with_time(duration=duration),
                   campaign=replace(GENTLE, **spec))


@pytest.fixture(scope="module")
def library(build_cache):
    return load_library(build_library("double", cache=build_cache), "double")


@pytest.fixture
def cache_env(build_cache, monkeypatch):
    """Workers (spawned processes) and the CLI build into the session's cache."""
    monkeypatch.setenv("CPFKIT_CACHE_DIR", str(build_cache))
    return build_cache


def _is_resource_tracker(process: psutil.Process) -> bool:
    """multiprocessing's resource tracker: one per parent process, it exits with it."""
    try:
        return any("resource_tracker" in part for part in process.cmdline())
    except psutil.Error:
        return False


def _no_stray_children():
    """Every Dask worker, nanny and scheduler process the campaign started has ended."""
    children = [p for p in psutil.Process().children(recursive=True)
                if not _is_resource_tracker(p)]
    _gone, alive = psutil.wait_procs(children, timeout=10)
    assert not alive, [(p.pid, p.cmdline()) for p in alive]


# ----------------------------------------------------------------------------- draws
def test_draws_depend_only_on_seed_and_run_id():
    s = default_scenario()
    assert draw_run(s, 11, 5) == draw_run(s, 11, 5)
    assert draw_run(s, 11, 5) != draw_run(s, 11, 6) != draw_run(s, 12, 5)
    # drawing other runs first changes nothing
    for k in range(5):
        draw_run(s, 11, k)
    first = draw_run(s, 11, 5)
    np.random.default_rng(0).random(100)
    assert draw_run(s, 11, 5) == first


def test_draws_stay_in_their_documented_ranges():
    spec = CampaignSpec(distance=3.0, speed=(0.2, 0.3), speed_sign="both",
                        yaw_rate=(-0.1, 0.2), abscissa=(1.0, 2.0),
                        gains={"k1": (0.5, 0.6), "b": (0.2, 0.4)})
    s = replace(default_scenario(), campaign=spec)
    signs = set()
    for k in range(300):
        d = draw_run(s, 3, k)
        assert set(d.gains) == {"k1", "b"}
        assert 0.5 <= d.gains["k1"] <= 0.6 and 0.2 <= d.gains["b"] <= 0.4
        for robot, (x, y, psi, v, r, s_) in zip(s.robots, d.initial, strict=True):
            assert 1.0 <= s_ <= 2.0 and -0.1 <= r <= 0.2
            assert -math.pi < psi <= math.pi
            assert 0.2 <= abs(v) <= 0.3
            signs.add(np.sign(v))
            theta = robot.path.start_angle + s_ / robot.path.radius  # ccw circle about 0
            px, py = robot.path.radius * math.cos(theta), robot.path.radius * math.sin(theta)
            assert math.hypot(x - px, y - py) <= 3.0 + 1e-12
        run = run_scenario(s, d)
        assert run.gains.k1 == d.gains["k1"] and run.coordination.b == d.gains["b"]
    assert signs == {-1.0, 1.0}


def test_link_drop_probability_zero_and_one():
    s = default_scenario()
    assert draw_run(replace(s, campaign=CampaignSpec(link_drop=0.0)), 0, 0).dropped == ()
    every = replace(s, campaign=CampaignSpec(link_drop=1.0))
    d = draw_run(every, 0, 0)
    assert d.dropped == tuple(s.graph.edge_list())
    assert run_scenario(every, d).graph.edge_list() == []


@pytest.mark.parametrize(("table", "fragment"), [
    ("distance = -1.0", "montecarlo.distance must be between 0 and"),
    ("speed = [0.5, 0.1]", "montecarlo.speed must be [lo, hi] with lo <= hi, got [0.5, 0.1]"),
    ("speed = [0.0, 0.1]", "montecarlo.speed[0] must be > 0, got 0.0"),
    ("speed = 0.3", "montecarlo.speed must be a range [lo, hi], got 0.3"),
    ("speed_sign = \"neg\"", "montecarlo.speed_sign must be one of 'positive', 'both'"),
    ("link_drop = 1.5", "montecarlo.link_drop must be a probability in [0, 1], got 1.5"),
    ("tolerance = 0.0", "montecarlo.tolerance must be > 0"),
    ("hold = 500.0", "montecarlo.hold must be < simulation.duration (200 s), got 500"),
    ("early_stop = 1", "montecarlo.early_stop must be a boolean, got 1"),
    ("colour = 1", "montecarlo.colour is not a known key"),
    ("gains = { k2 = [0.5, 2.0] }", "montecarlo.gains.k2[1] must be between 1e-06 and 1"),
    ("gains = { q = [0.5, 2.0] }", "montecarlo.gains.q is not a known key"),
])
def test_bad_montecarlo_tables_name_the_key(table, fragment):
    import tomllib
    from decimal import Decimal

    doc = tomllib.loads(BASE + f"\n[montecarlo]\n{table}\n", parse_float=Decimal)
    with pytest.raises(ScenarioError) as info:
        parse_scenario(doc)
    assert fragment in str(info.value)


def test_smooth_sigma_needs_drawn_eps0_above_delta():
    import tomllib
    from decimal import Decimal

    text = BASE.replace("b = 1.0", "b = 1.0\nsigma = \"smooth\"\ndelta = 0.1")
    doc = tomllib.loads(text + "\n[montecarlo]\ngains = { eps0 = [0.05, 1.0] }\n",
                        parse_float=Decimal)
    with pytest.raises(ScenarioError, match=r"montecarlo.gains.eps0 must be > gains.delta"):
        parse_scenario(doc)


# ------------------------------------------------------------------------- one run
def test_lyapunov_of_the_c_library_is_the_symbolic_one(library):
    result = simulate(default_scenario().with_time(duration=20.0), backend="casadi")
    values = library.lyapunov(result.scenario.fleet_data(), np.array(result.states))
    reference = result.lyapunov()
    np.testing.assert_allclose(values[..., 0], reference.V, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(values[..., 1], reference.V2, rtol=1e-12, atol=1e-14)


def test_a_run_without_early_stop_is_the_simulation(library):
    s = replace(default_scenario(), campaign=CampaignSpec(early_stop=False))
    record, trajectory = check_run(s, library, keep_trajectory=True)
    sim = simulate(default_scenario())
    assert record.stop_time == 200.0
    np.testing.assert_array_equal(trajectory.states, sim.states)
    assert record.settling_time == sim.settling_time() == 32.0
    assert record.converged and record.outcome == "converged"
    assert record.peak_N == max(p.value for p in _peaks(sim, "N"))
    assert record.crossings == 0 and record.v2_monotone


def _peaks(sim, name):
    from cpfkit.simulation.metrics import peak_abs

    return peak_abs(sim.t, sim.series(name))


def test_early_stop_keeps_the_verdict_and_the_settling_time(library):
    base = _gentle()
    for k in range(12):
        draw = draw_run(base, 2, k)
        early, _ = check_run(run_scenario(base, draw), library, k)
        full, _ = check_run(run_scenario(replace(base, campaign=replace(
            base.campaign, early_stop=False)), draw), library, k)
        assert early.converged == full.converged
        assert early.settling_time == full.settling_time
        assert early.outcome == full.outcome
        if early.converged:
            assert early.stop_time < full.stop_time == 60.0
            assert early.stop_time - early.settling_time == pytest.approx(10.0, abs=1.0)


def test_judged_steps_leave_out_sign_changes_wraps_and_paper_kinks():
    v = np.array([[1.0], [1.0], [-1.0], [-1.0], [-1.0], [-1.0]])
    psi_e = np.array([[0.0], [0.1], [0.2], [3.1], [-3.1], [-3.0]])
    y_e = np.array([[1.0], [1.0], [1.0], [1.0], [1.0], [-1.0]])
    assert psi_e_wraps(psi_e).ravel().tolist() == [False, False, False, True, False]
    assert judged_steps(v, psi_e, y_e, False).ravel().tolist() == [True, False, True, False,
                                                                   True]
    assert judged_steps(v, psi_e, y_e, True).ravel().tolist() == [True, False, True, False,
                                                                  False]


@pytest.mark.parametrize(("law", "outcome"), [(WrongTorque(), "v2_rise"),
                                              (TargetOffset(), "v2_rise")])
def test_the_campaign_catches_a_wrong_law(build_cache, law, outcome):
    """Mutants of the law compiled into the C: the campaign must fail, with the right outcome."""
    s = replace(_gentle(), law=law)
    result = run_campaign(s, 6, 1, engine="loop", cache=build_cache)
    counts = result.counts()
    assert counts[outcome] >= 1, counts
    assert not result.passed and result.failures()
    assert all(r.outcome in FAILURES for r in result.records if r.run in result.failures())
    honest = run_campaign(_gentle(), 6, 1, engine="loop", cache=build_cache)
    assert honest.passed, honest.counts()
    assert honest.counts()["converged"] >= 1


def test_a_run_that_settles_too_late_has_not_converged(library):
    s = _gentle(duration=12.0, hold=8.0)
    records = [check_run(run_scenario(s, draw_run(s, 0, k)), library)[0] for k in range(10)]
    record = next(r for r in records if r.crossings == 0)
    assert record.v2_monotone
    assert not record.converged and record.outcome == "not_converged"
    assert record.stop_time == 12.0


def test_a_diverging_campaign_writes_only_finite_numbers(cache_env, tmp_path, capsys):
    """Huge gains make the integration leave the floats: the runs are `diverged` failures,
    cut before the first sample whose state or outputs are not finite."""
    scenario = tmp_path / "stiff.toml"
    scenario.write_text(BASE.replace("k1 = 1.0", "k1 = 1e6").replace("k3 = 1.0", "k3 = 1e6")
                        .replace("k4 = 2.0", "k4 = 1e6").replace("duration = 200.0",
                                                                 "duration = 20.0"))
    out = tmp_path / "mc"
    assert main(["montecarlo", "--scenario", str(scenario), "--runs", "6", "--seed", "0",
                 "--workers", "1", "--out", str(out), "--format", "json"]) == 1
    text = capsys.readouterr().out
    summary = json.loads(text)
    assert summary["counts"]["diverged"] >= 1 and not summary["passed"]
    for name in ("runs.csv", "summary.json"):
        content = (out / name).read_text().lower()
        assert "nan" not in content and "inf" not in content, name
    rows = (out / "runs.csv").read_text().splitlines()
    header = rows[0].split(",")
    for row in rows[1:]:
        cells = dict(zip(header, row.split(","), strict=True))
        if cells["outcome"] == "diverged":
            assert cells["settling_time"] == "" and cells["converged"] == "0"


def test_smooth_sigma_from_the_command_line_checks_the_drawn_eps0(tmp_path, capsys):
    scenario = tmp_path / "eps.toml"
    scenario.write_text(BASE + "\n[montecarlo.gains]\neps0 = [0.01, 0.04]\n")
    out = tmp_path / "mc"
    assert main(["montecarlo", "--scenario", str(scenario), "--runs", "2", "--seed", "0",
                 "--sigma", "smooth", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "montecarlo.gains.eps0 must be > gains.delta = 0.05" in err and not out.exists()


def test_worst_runs_put_failures_first(build_cache):
    result = run_campaign(_gentle(duration=12.0, hold=8.0), 5, 4, engine="loop",
                          cache=build_cache)
    ranked = sorted(result.records, key=worst_order)
    assert [r.run for r in result.worst(5)] == [r.run for r in ranked]
    assert ranked[0].outcome in FAILURES or not result.failures()


# --------------------------------------------------------------------------- engines
def test_runs_csv_is_identical_for_any_worker_count_and_scheduler(cache_env):
    from distributed import LocalCluster

    scenario = default_scenario()
    texts = {}
    texts["loop"] = runs_csv(run_campaign(scenario, 24, 9, engine="loop", batch_size=5))
    texts["1 worker"] = runs_csv(run_campaign(scenario, 24, 9, workers=1))
    texts["2 workers"] = runs_csv(run_campaign(scenario, 24, 9, workers=2, batch_size=3))
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        texts["external"] = runs_csv(run_campaign(scenario, 24, 9,
                                                  scheduler=cluster.scheduler_address,
                                                  batch_size=7))
    assert len(set(texts.values())) == 1, {k: len(v) for k, v in texts.items()}
    assert texts["loop"].count("\n") == 25
    _no_stray_children()


def test_an_unreachable_scheduler_is_an_error_with_exit_2(cache_env, tmp_path, capsys):
    out = tmp_path / "mc"
    assert main(["montecarlo", "--runs", "2", "--seed", "0", "--scheduler",
                 "tcp://127.0.0.1:9", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--scheduler tcp://127.0.0.1:9 cannot be reached" in err and "Traceback" not in err
    assert not out.exists()


# ------------------------------------------------------------------------------ CLI
def test_cli_campaign_replay_reproduces_the_worst_run(cache_env, tmp_path, capsys):
    out = tmp_path / "mc"
    assert main(["montecarlo", "--runs", "16", "--seed", "3", "--workers", "2",
                 "--out", str(out), "--format", "json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert sum(summary["counts"].values()) == 16 and summary["passed"]
    assert {p.name for p in (out / "figures").iterdir()} >= {"starts.png",
                                                              "settling_histogram.png"}
    worst = summary["worst_runs"][0]["run"]
    rows = (out / "runs.csv").read_text().splitlines()
    replayed = tmp_path / "replay"
    assert main(["montecarlo", "--seed", "3", "--replay", str(worst), "--out",
                 str(replayed)]) == 0
    text = capsys.readouterr().out
    replay_rows = (replayed / "runs.csv").read_text().splitlines()
    assert replay_rows[0] == rows[0]
    assert replay_rows[1] == rows[1 + worst]  # the same numbers, digit for digit
    assert f"run {worst}:" in text
    assert (replayed / "trajectory.csv").is_file()
    trajectory = np.loadtxt(replayed / "trajectory.csv", delimiter=",", skiprows=1)
    stop = float(rows[1 + worst].split(",")[rows[0].split(",").index("stop_time")])
    assert trajectory[-1, 0] == pytest.approx(stop)
    _no_stray_children()


def test_cli_exit_1_lists_the_failing_runs(cache_env, tmp_path, capsys):
    # A horizon too short for the hold: the runs that keep their speed sign cannot converge.
    scenario = tmp_path / "short.toml"
    scenario.write_text(BASE.replace("duration = 200.0", "duration = 6.0")
                        + "\n[montecarlo]\ndistance = 1.0\nabscissa = [0.0, 0.0]\n"
                          "yaw_rate = [0.0, 0.0]\nhold = 5.0\n")
    out = tmp_path / "mc"
    assert main(["montecarlo", "--scenario", str(scenario), "--runs", "4", "--seed", "0",
                 "--workers", "1", "--out", str(out)]) == 1
    text = capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert summary["failures"] and not summary["passed"]
    assert "FAILED:" in text
    assert ", ".join(str(k) for k in summary["failures"]) in text


def test_the_near_starts_example_judges_convergence_and_drops_links(build_cache):
    from pathlib import Path

    from cpfkit.simulation.scenario import load_scenario

    example = Path(__file__).parents[1] / "examples" / "near_starts.toml"
    result = run_campaign(load_scenario(example), 40, 1, engine="loop", cache=build_cache)
    counts = result.counts()
    assert result.passed, counts
    assert counts["converged"] >= 10 and counts["outside_prop2"] >= 1, counts
    for draw, record in zip(result.draws, result.records, strict=True):
        if record.outcome == "outside_prop2":
            assert draw.dropped and not (record.reachable and record.condition17)


@pytest.mark.parametrize(("argv", "fragment"), [
    (["--runs", "0", "--seed", "0"], "--runs must be between 1 and 1000000"),
    (["--runs", "2", "--seed", "-1"], "--seed must be >= 0, got -1"),
    (["--runs", "2", "--seed", "0", "--workers", "0"], "--workers"),
    (["--runs", "2", "--seed", "0", "--scheduler", "localhost"],
     "--scheduler must be an address tcp://host:port, got 'localhost'"),
    (["--seed", "0"], "--runs is required"),
    (["--runs", "5", "--seed", "0", "--replay", "5"],
     "--replay must be a run id between 0 and 4, got 5"),
])
def test_cli_bad_arguments_exit_2(tmp_path, capsys, argv, fragment):
    out = tmp_path / "mc"
    assert main(["montecarlo", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert fragment in err and "Traceback" not in err
    assert not out.exists()


def test_cli_keeps_a_filled_out_without_force(cache_env, tmp_path, capsys):
    out = tmp_path / "mc"
    out.mkdir()
    (out / "mine.txt").write_text("keep")
    assert main(["montecarlo", "--runs", "2", "--seed", "0", "--out", str(out)]) == 2
    assert "use --force" in capsys.readouterr().err
    assert [p.name for p in out.iterdir()] == ["mine.txt"]
