"""What a Monte Carlo campaign wrote: ``runs.csv``, ``timings.csv``, ``summary.json``, text.

``runs.csv`` has one row per run, sorted by run id, with its draws and its
record (see :mod:`cpfkit.simulation.run_check`). Its numbers are written with
``repr`` (they read back bit-exactly) and it holds nothing that depends on the
machine, so the same campaign gives the same file byte for byte whatever the
workers, the batches or the scheduler. The wall time of each run is in
``timings.csv``.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Iterable
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from cpfkit.simulation.campaign import CampaignResult
from cpfkit.simulation.montecarlo import RunDraw
from cpfkit.simulation.run_check import (
    FAILURES,
    LYAPUNOV_ATOL,
    LYAPUNOV_RTOL,
    REFINE_FACTOR,
    RunRecord,
)
from cpfkit.simulation.scenario import ROBOT_STATE_KEYS, Scenario
from cpfkit.symbolic.control_law import law_options
from cpfkit.symbolic.robot import ROBOT_GAIN_NAMES

__all__ = ["OUTCOME_TEXT", "PERCENTILES", "campaign_summary", "format_campaign",
           "replay_summary", "run_row", "runs_columns", "runs_csv", "runs_table", "summary_json",
           "timings_csv", "write_campaign"]

#: Percentiles of ``summary.json``.
PERCENTILES = (50, 90, 95, 99, 100)
#: Worst runs listed in ``summary.json`` and on the terminal.
WORST_LISTED = 10
#: Failing run ids listed on the terminal (all of them are in ``summary.json``).
FAILURES_SHOWN = 20
#: What each outcome means, for the terminal and the summary.
OUTCOME_TEXT = {
    "diverged": "FAILED: the integration left the floats",
    "v2_rise": f"FAILED: V2 rose on a step where sign(v) was constant, also at dt/{REFINE_FACTOR}",
    "coarse_step": f"V2 rose at the scenario's dt but not at dt/{REFINE_FACTOR}: the step is "
                   "too coarse for this start (reduce simulation.dt)",
    "speed_crossing": "v reached 0 (outside Proposition 1's assumption; not judged)",
    "outside_prop2": "no globally reachable vertex, or (17) fails: outside Proposition 2",
    "converged": "converged and held",
    "not_converged": "FAILED: the errors did not stay below the tolerance for the hold",
}
_RECORD_COLUMNS = ("outcome", "converged", "settling_time", "stop_time", "peak_F", "peak_N",
                   "crossings", "wraps", "v2_monotone", "v2_max_rise", "refined_v2_max_rise",
                   "v_monotone", "reachable", "condition17", "final_error")


def runs_columns(n: int, gains: tuple[str, ...], drops: bool) -> list[str]:
    """Columns of ``runs.csv`` for n robots, the drawn ``gains`` and whether links drop.

    Examples
    --------
    >>> runs_columns(1, ("k1",), False)[:8]
    ['run', 'x_1', 'y_1', 'psi_1', 'v_1', 'r_1', 's_1', 'k1']
    """
    return (["run"] + [f"{k}_{i + 1}" for i in range(n) for k in ROBOT_STATE_KEYS] + list(gains)
            + (["dropped"] if drops else []) + list(_RECORD_COLUMNS))


def _cell(value: object) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def run_row(draw: RunDraw, record: RunRecord, gains: tuple[str, ...], drops: bool
            ) -> list[str]:
    """One row of ``runs.csv``."""
    row = [str(record.run)] + [_cell(float(x)) for state in draw.initial for x in state]
    row += [_cell(draw.gains[g]) for g in gains]
    if drops:
        row.append(";".join(f"{i}:{j}" for i, j in draw.dropped))
    row += [_cell(getattr(record, c)) for c in _RECORD_COLUMNS]
    return row


def runs_table(scenario: Scenario, pairs: Iterable[tuple[RunDraw, RunRecord]]) -> str:
    """``runs.csv`` text for ``(draw, record)`` pairs of a campaign on ``scenario``."""
    gains = tuple(g for g in ROBOT_GAIN_NAMES if g in scenario.campaign.gains)
    drops = scenario.campaign.link_drop > 0
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(runs_columns(scenario.n, gains, drops))
    for draw, record in pairs:
        writer.writerow(run_row(draw, record, gains, drops))
    return buffer.getvalue()


def runs_csv(result: CampaignResult) -> str:
    """The text of ``runs.csv`` (see the module)."""
    return runs_table(result.scenario, zip(result.draws, result.records, strict=True))


def timings_csv(result: CampaignResult) -> str:
    """The text of ``timings.csv``: ``run, wall_time_s`` (seconds on its worker)."""
    lines = ["run,wall_time_s"] + [f"{r.run},{r.wall_time!r}" for r in result.records]
    return "\n".join(lines) + "\n"


def _percentiles(values: list[float]) -> dict[str, float] | None:
    if not values:
        return None
    p = np.percentile(np.asarray(values, dtype=float), PERCENTILES)
    return {f"p{q}": float(x) for q, x in zip(PERCENTILES, p, strict=True)}


def _record(record: RunRecord) -> dict[str, Any]:
    out = asdict(record)
    out.pop("wall_time")
    return out


def campaign_summary(result: CampaignResult) -> dict[str, Any]:
    """``summary.json``: the campaign's settings, counts per outcome, percentiles, worst runs.

    Keys: ``scenario``, ``seed``, ``runs``, ``law``, ``dt``, ``duration``,
    ``campaign`` (the ``[montecarlo]`` ranges and tolerances, ``hold_s`` the
    hold used), ``lyapunov_check`` (the slack and the steps left out),
    ``counts`` (per outcome), ``outcomes`` (what each means), ``passed``,
    ``failures`` (every failing run id), ``judged_runs`` (the runs judged for
    convergence: their speed kept its sign and Proposition 2 covers them),
    ``crossing_runs`` (runs whose v reached 0, and how many of them converged
    all the same), ``v_monotone_runs``,
    ``settling_time`` (percentiles over the runs that settled), ``peak_F``,
    ``peak_N`` (percentiles over all runs), ``worst_runs`` and ``timing``
    (engine, workers, wall and startup seconds, runs per second).
    """
    records = result.records
    spec = result.scenario.campaign
    crossing = [r for r in records if r.crossings]
    settled = [r.settling_time for r in records if r.settling_time is not None]
    cpu = sum(r.wall_time for r in records)
    return {
        "scenario": result.scenario.name, "seed": result.seed, "runs": result.runs,
        "law": law_options(result.scenario.law), "dt": result.scenario.dt,
        "duration": result.scenario.duration,
        "campaign": {**spec.as_dict(), "hold_s": spec.hold_for(result.scenario.duration)},
        "lyapunov_check": {
            "rule": "V2[k+1] - V2[k] <= atol + rtol * |V2[k]| on every judged step",
            "atol": LYAPUNOV_ATOL, "rtol": LYAPUNOV_RTOL,
            "steps_left_out": ["sign(v) changes or v = 0", "psi_e wraps at +-pi",
                               "y_e changes sign (paper's sigma only: N jumps there)"],
            "refine_factor": REFINE_FACTOR},
        "counts": result.counts(), "outcomes": OUTCOME_TEXT, "passed": result.passed,
        "failures": list(result.failures()),
        "crossing_runs": {"runs": len(crossing),
                          "converged": sum(r.converged for r in crossing)},
        "judged_runs": sum(r.outcome in ("converged", "not_converged") for r in records),
        "v_monotone_runs": sum(r.v_monotone for r in records),
        "settling_time": _percentiles(settled),
        "peak_F": _percentiles([r.peak_F for r in records]),
        "peak_N": _percentiles([r.peak_N for r in records]),
        "worst_runs": [_record(r) for r in result.worst(WORST_LISTED)],
        "timing": {"engine": result.engine, "kernel": result.kernel,
                   "scheduler": result.scheduler,
                   "workers": result.workers, "batch_size": result.batch_size,
                   "wall_time_s": result.wall_time, "startup_time_s": result.startup_time,
                   "run_seconds_total": cpu,
                   "runs_per_second": result.runs / result.wall_time
                   if result.wall_time > 0 else None},
    }


def summary_json(summary: dict[str, Any]) -> str:
    """``summary`` as indented JSON (strict: a NaN or an infinity is an error, never written)."""
    return json.dumps(summary, indent=2, sort_keys=True, allow_nan=False) + "\n"


def _settled(value: float | None) -> str:
    return "not settled" if value is None else f"{value:g} s"


def format_campaign(summary: dict[str, Any]) -> str:
    """The terminal report of a campaign summary."""
    c = summary["campaign"]
    law = summary["law"]
    t = summary["timing"]
    lines = [f"{summary['scenario']}: {summary['runs']} runs, seed {summary['seed']}, "
             f"sigma {law['sigma']}, dt {summary['dt']:g} s, horizon {summary['duration']:g} s, "
             f"tolerance {c['tolerance']:g}, hold {c['hold_s']:g} s"
             + (", early stop" if c["early_stop"] else ""),
             f"{t['workers']} worker(s) ({t['engine']}"
             + (f", {t['scheduler']}" if t["scheduler"] else "") + f", {t['kernel']} kernel): "
             f"{t['wall_time_s']:.1f} s"
             f" ({t['runs_per_second'] or 0:.1f} runs/s), startup {t['startup_time_s']:.1f} s",
             "outcomes:"]
    for name, count in summary["counts"].items():
        if count:
            lines.append(f"  {name:15s} {count:7d}  {summary['outcomes'][name]}")
    cr = summary["crossing_runs"]
    if cr["runs"]:
        lines.append(f"runs whose v reached 0: {cr['runs']}, of which {cr['converged']} "
                     f"converged all the same")
    if summary["settling_time"]:
        s = summary["settling_time"]
        lines.append(f"settling time: median {s['p50']:.4g} s, p95 {s['p95']:.4g} s, "
                     f"max {s['p100']:.4g} s")
    lines.append(f"peak |F|: median {summary['peak_F']['p50']:.3g}, max "
                 f"{summary['peak_F']['p100']:.3g} N; peak |N|: median "
                 f"{summary['peak_N']['p50']:.3g}, max {summary['peak_N']['p100']:.3g} N m")
    worst = summary["worst_runs"][:3]
    lines.append("worst runs: " + "; ".join(
        f"run {w['run']} ({w['outcome']}, {_settled(w['settling_time'])}, peak |N| "
        f"{w['peak_N']:.3g})" for w in worst))
    failures = summary["failures"]
    if failures:
        shown = ", ".join(str(k) for k in failures[:FAILURES_SHOWN])
        more = f" and {len(failures) - FAILURES_SHOWN} more" if len(failures) > FAILURES_SHOWN \
            else ""
        lines.append(f"FAILED: {len(failures)} run(s) contradict Propositions 1-2: {shown}"
                     f"{more}")
    else:
        coarse = summary["counts"]["coarse_step"]
        v2 = (f"V2 was non-increasing wherever sign(v) was constant in all {summary['runs']} "
              f"runs" + (f" ({coarse} of them only at dt/{REFINE_FACTOR}: reduce simulation.dt)"
                         if coarse else ""))
        if summary["judged_runs"]:
            lines.append(f"PASSED: all {summary['judged_runs']} runs whose speed kept its sign "
                         f"(and that Proposition 2 covers) converged, and {v2}")
        else:
            lines.append(f"PASSED, but no run was judged for convergence (in every run some "
                         f"speed reached 0, or Proposition 2 does not cover the run); {v2}")
    return "\n".join(lines)


def write_campaign(result: CampaignResult, root: Path) -> dict[str, Any]:
    """Write ``runs.csv``, ``timings.csv`` and ``summary.json`` into ``root``; the summary."""
    summary = campaign_summary(result)
    (root / "runs.csv").write_text(runs_csv(result), encoding="utf-8")
    (root / "timings.csv").write_text(timings_csv(result), encoding="utf-8")
    (root / "summary.json").write_text(summary_json(summary), encoding="utf-8")
    return summary


def replay_summary(draw: RunDraw, record: RunRecord, scenario_name: str, seed: int
                   ) -> dict[str, Any]:
    """The ``summary.json`` of ``--replay``: the run's draw and record."""
    return {"scenario": scenario_name, "seed": seed, "run": record.run,
            "draw": {"initial": [dict(zip(ROBOT_STATE_KEYS, s, strict=True)) for s in draw.initial],
                     "gains": draw.gains, "dropped": [list(e) for e in draw.dropped]},
            "record": _record(record), "failed": record.outcome in FAILURES,
            "outcome_text": OUTCOME_TEXT[record.outcome]}

