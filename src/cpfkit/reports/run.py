"""``cpfkit run``: the whole design in one call, from the proofs to the figures.

:func:`run` stages, for one scenario:

1. the verification claims, with the scenario's gains and law (which sigma;
   in worker processes, beside the stages below);
2. the eigen-analysis of the scenario's graph, gains a, b and radii, with the
   exact certificate and the single-link failures;
3. the generated C package, written to ``OUT/c``;
4. the simulation with that C (``OUT/trajectory.csv``);
5. the figures (``OUT/figures``, and ``OUT/fleet.gif`` on request);
6. ``OUT/report.md``, a self-contained ``OUT/report.html`` and ``OUT/summary.json``.

Everything is written into a temporary directory beside ``OUT`` and moved
into place at the end, so a failed run leaves nothing behind and an existing
non-empty ``OUT`` is replaced only with ``force``.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from types import MappingProxyType

from cpfkit.codegen.package import generate_package, write_package
from cpfkit.coordination.analysis import EigenReport, eigen_report
from cpfkit.errors import CpfkitError
from cpfkit.reports.animation import write_animation
from cpfkit.reports.document import render_html, render_markdown
from cpfkit.reports.output import atomic_directory
from cpfkit.reports.run_report import (
    FIGURE_DIR,
    FIGURE_FORMATS,
    report_blocks,
    run_figures,
    write_figures,
)
from cpfkit.reports.run_result import PACKAGE_DIR, RunResult
from cpfkit.reports.trajectory import write_trajectory_csv
from cpfkit.simulation.backends import DivergenceError, Progress
from cpfkit.simulation.rates import compare_rates
from cpfkit.simulation.scenario import Scenario, load_scenario
from cpfkit.simulation.simulate import SimulationResult, simulate
from cpfkit.verification.registry import ClaimResult, ClaimRun, VerifyContext

__all__ = ["DEFAULT_OUT", "RunError", "StageCallback", "run"]

#: Default output directory (relative to the current directory).
DEFAULT_OUT = "cpfkit-run"

#: ``on_stage(stage, seconds, detail)``: ``seconds`` is None when a stage starts.
StageCallback = Callable[[str, "float | None", str], None]


class RunError(CpfkitError, ValueError):
    """An option of :func:`run` is invalid."""


def _claims_detail(results: list[ClaimResult]) -> str:
    failed = [r.id for r in results if not r.passed]
    return (f"{len(results) - len(failed)} of {len(results)} claims hold"
            + (f"; failing: {', '.join(failed)}" if failed else ""))


def _eigen_detail(e: EigenReport) -> str:
    c = e.condition17
    if not e.globally_reachable:
        return f"NOT coordinated: no globally reachable vertex ({e.sink_components} sinks)"
    word = "coordinated" if e.coordinated else "NOT coordinated"
    return (f"{word}: (17) a^2/b = {c.lhs:.4g} vs {c.rhs:.4g}; spectral abscissa "
            f"{e.spectral_abscissa:.4g}")


def _simulation_detail(sim: SimulationResult | None, error: str | None) -> str:
    if sim is None:
        return f"diverged: {error}"
    settled = sim.settling_time()
    crossings = len(sim.crossings)
    return (f"{sim.t.size - 1} steps; "
            + (f"settled at t = {settled:g} s" if settled is not None else "NOT settled")
            + ("; no v = 0 crossing" if not crossings else f"; {crossings} v = 0 crossings"))


def run(scenario: Scenario | str | Path | None = None, out: str | Path = DEFAULT_OUT, *,
        force: bool = False, figure_format: str = "png", animate: bool = False,
        jobs: int | None = None, on_stage: StageCallback | None = None,
        on_steps: Progress | None = None, cache: str | Path | None = None) -> RunResult:
    """Run the whole design of ``scenario`` and write its report to ``out``.

    Parameters
    ----------
    scenario : Scenario, path or None
        The scenario, a scenario TOML file, or None for the built-in Section IV
        scenario.
    out : path
        Output directory; a non-empty one is replaced only with ``force``.
    force : bool
        Replace a non-empty ``out``.
    figure_format : {"png", "svg", "pdf"}
        Format of the figure files (the HTML embeds PNG or SVG).
    animate : bool
        Also write ``fleet.gif``.
    jobs : int, optional
        Worker processes for the claims (default: one per CPU; 1 checks them
        in this process). They are started with ``spawn``: a script must call
        :func:`run` under ``if __name__ == "__main__":`` (see
        :class:`~cpfkit.verification.registry.ClaimRun`).
    on_stage : callable, optional
        ``on_stage(stage, seconds, detail)`` when a stage starts (``seconds``
        None) and ends.
    on_steps : callable, optional
        ``on_steps(done, total)`` during the simulation.
    cache : path, optional
        Build cache of the C library.

    Returns
    -------
    RunResult
        Its :attr:`~RunResult.exit_code` is 0 when every condition holds.

    Raises
    ------
    RunError
        For an unknown ``figure_format``.
    ScenarioError, GraphError, GainsError
        For a bad scenario.
    OutputExistsError
        If ``out`` is a file, or a non-empty directory without ``force``.
    CodegenError
        If the C library cannot be built.
    """
    if figure_format not in FIGURE_FORMATS:
        raise RunError(f"figure_format must be one of {', '.join(FIGURE_FORMATS)}, "
                       f"got {figure_format!r}")
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    notify = on_stage or (lambda stage, seconds, detail: None)
    start = time.perf_counter()
    seconds: dict[str, float] = {}

    def finished(stage: str, began: float, detail: str) -> None:
        seconds[stage] = time.perf_counter() - began
        notify(stage, seconds[stage], detail)

    target = Path(out)
    with atomic_directory(target, force=force) as tmp:
        with ClaimRun(context=VerifyContext(gains=scenario.gains, law=scenario.law),
                      jobs=jobs) as claims:
            workers = claims.jobs if claims.in_background else 0
            notify("claims", None,
                   f"checking the claims in {workers} worker processes beside the other stages"
                   if workers else "the claims are checked in this process after the others")
            began = time.perf_counter()
            eigen = eigen_report(scenario.graph, scenario.coordination,
                                 radii=[robot.path.radius for robot in scenario.robots],
                                 exact=True, link_failures=True,
                                 formation=scenario.formation)
            finished("eigen", began, _eigen_detail(eigen))

            began = time.perf_counter()
            package = generate_package(scenario.fleet_data())  # the fleet carries the law
            (tmp / PACKAGE_DIR).mkdir()
            write_package(package, tmp / PACKAGE_DIR)
            finished("codegen", began, f"{len(package.files)} files, {package.size / 1024:.1f} "
                                       f"KiB in {PACKAGE_DIR}/")

            began = time.perf_counter()
            simulation: SimulationResult | None = None
            error = None
            files: dict[str, str] = {}
            try:
                simulation = simulate(scenario, backend="c", progress=on_steps, cache=cache)
            except DivergenceError as exc:
                error = str(exc)
            if simulation is not None:
                write_trajectory_csv(simulation, tmp / "trajectory.csv")
                files["trajectory.csv"] = "trajectory.csv"
            finished("simulate", began, _simulation_detail(simulation, error))

            began = time.perf_counter()
            rates = None if simulation is None else compare_rates(simulation)
            figures = run_figures(simulation, eigen, rates=rates)
            written = write_figures(figures, tmp, figure_format)
            files.update(written.files)
            if animate and simulation is not None:
                write_animation(simulation, tmp / "fleet.gif")
                files["animation"] = "fleet.gif"
            finished("figures", began, f"{len(figures)} {figure_format.upper()} files in "
                                       f"{FIGURE_DIR}/" + (" and fleet.gif" if animate and
                                                           simulation is not None else ""))
            results = claims.results()
            seconds["claims"] = claims.seconds or 0.0
            notify("claims", seconds["claims"], _claims_detail(results))

        began = time.perf_counter()
        files.update({"report.md": "report.md", "report.html": "report.html",
                      "summary.json": "summary.json"})
        seconds["total"] = began - start  # so far; summary.json has the final total
        result = RunResult(scenario=scenario, out=target, claims=tuple(results), eigen=eigen,
                           package=package, simulation=simulation, simulation_error=error,
                           files=MappingProxyType(files),
                           captions=MappingProxyType({f.name: f.caption for f in figures}),
                           stage_seconds=MappingProxyType(dict(seconds)),
                           claim_workers=workers,
                           rates=rates)
        blocks = report_blocks(result)
        (tmp / "report.md").write_text(render_markdown(blocks), encoding="utf-8")
        (tmp / "report.html").write_text(
            render_html(blocks, f"cpfkit run: {scenario.name}", written.images),
            encoding="utf-8")
        seconds["report"] = time.perf_counter() - began
        seconds.pop("total")  # the final total, listed after the report stage
        seconds["total"] = time.perf_counter() - start
        result = replace(result, stage_seconds=MappingProxyType(dict(seconds)))
        (tmp / "summary.json").write_text(
            json.dumps(result.summary(), indent=2, allow_nan=False) + "\n", encoding="utf-8")
        notify("report", seconds["report"], "report.md, report.html, summary.json")
    return result
