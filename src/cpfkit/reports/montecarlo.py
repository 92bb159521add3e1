"""``cpfkit montecarlo`` as a library call: a campaign, or one replayed run, and its files.

:func:`montecarlo` runs the campaign (:func:`~cpfkit.simulation.campaign.run_campaign`),
replays its worst run, and writes into ``out``::

    runs.csv                one row per run: id, draws, outcome and checks
    timings.csv             the wall time of each run
    summary.json            counts per outcome, percentiles, worst runs, settings
    worst_run.csv           the worst run's trajectory (columns as cpfkit simulate)
    figures/starts.png      start positions coloured by settling time
    figures/settling_histogram.png
    figures/worst_runK_overview.png, figures/worst_runK_lyapunov.png

:func:`replay` runs one run alone and writes its ``runs.csv`` row (the same
line as in the campaign's file), ``trajectory.csv``, ``summary.json`` and
figures. Both write atomically (:func:`~cpfkit.reports.output.atomic_directory`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from cpfkit.reports.campaign import replay_summary, runs_table, summary_json, write_campaign
from cpfkit.reports.campaign_figures import campaign_figures, replay_figures
from cpfkit.reports.output import atomic_directory
from cpfkit.reports.run_report import write_figures
from cpfkit.reports.trajectory import write_trajectory_csv
from cpfkit.simulation.campaign import (
    CampaignError,
    CampaignResult,
    Progress,
    replay_run,
    run_campaign,
)
from cpfkit.simulation.montecarlo import RunDraw
from cpfkit.simulation.run_check import FAILURES, RunRecord
from cpfkit.simulation.scenario import Scenario

__all__ = ["Replay", "montecarlo", "replay"]


@dataclass(frozen=True)
class Replay:
    """One run replayed: its draw, record, ``summary.json`` content and row of ``runs.csv``."""

    draw: RunDraw
    record: RunRecord
    summary: dict[str, Any]
    row: str

    @property
    def failed(self) -> bool:
        """Whether the run contradicts Propositions 1-2."""
        return self.record.outcome in FAILURES


def _same(a: RunRecord, b: RunRecord) -> bool:
    return replace(a, wall_time=0.0) == replace(b, wall_time=0.0)


def montecarlo(scenario: Scenario, runs: int, seed: int, out: str | Path, *,
               force: bool = False, workers: int | None = None, scheduler: str | None = None,
               progress: Progress | None = None, figure_format: str = "png",
               kernel: str = "scalar") -> tuple[CampaignResult, dict[str, Any]]:
    """Run the campaign and write its files into ``out`` (see the module).

    Raises
    ------
    CampaignError
        If the cluster fails, or the worst run's replay does not reproduce it.
    OutputError
        If ``out`` cannot be written (nothing is left behind).
    """
    with atomic_directory(out, force=force) as tmp:
        result = run_campaign(scenario, runs, seed, workers=workers, scheduler=scheduler,
                              progress=progress, kernel=kernel)
        summary = write_campaign(result, tmp)
        worst = result.worst(1)[0]
        _draw, record, simulation = replay_run(scenario, seed, worst.run, kernel=result.kernel)
        if not _same(record, worst):
            raise CampaignError(f"the replay of run {worst.run} differs from the campaign's "
                                f"record: {record} != {worst}")
        write_trajectory_csv(simulation, tmp / "worst_run.csv")
        write_figures(campaign_figures(result, simulation, worst.run), tmp, figure_format)
    return result, summary


def replay(scenario: Scenario, seed: int, run: int, out: str | Path, *, force: bool = False,
           figure_format: str = "png", kernel: str = "scalar") -> Replay:
    """Run ``run`` of the campaign with ``seed`` alone (with ``kernel``) and write it into
    ``out``."""
    with atomic_directory(out, force=force) as tmp:
        draw, record, simulation = replay_run(scenario, seed, run, kernel=kernel)
        table = runs_table(scenario, [(draw, record)])
        (tmp / "runs.csv").write_text(table, encoding="utf-8")
        write_trajectory_csv(simulation, tmp / "trajectory.csv")
        summary = replay_summary(draw, record, scenario.name, seed)
        (tmp / "summary.json").write_text(summary_json(summary), encoding="utf-8")
        write_figures(replay_figures(simulation, run), tmp, figure_format)
    return Replay(draw, record, summary, table.splitlines()[1])
