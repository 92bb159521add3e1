"""``cpfkit run``: the whole design of a scenario, from the proofs to the report, in one command.

It parses the options, calls :func:`cpfkit.reports.run.run`, shows one line per
stage on stderr and prints the summary (text or JSON) on stdout. Exit 0 when
every claim holds, a globally reachable vertex exists, (17) holds, the
simulation converged and no speed reached v = 0; 1 when a condition fails (the
report is written and its verdict names the condition); 2 for bad input
(nothing is written).
"""

from __future__ import annotations

import argparse
import json
import sys

from cpfkit.verification.registry import default_jobs

__all__ = ["DEFAULT_OUT", "FIGURE_FORMATS", "register", "run"]

#: Defaults and choices of the options (those of :mod:`cpfkit.reports.run`; the library is
#: imported only when the command runs, so that the claim workers start at once).
DEFAULT_OUT = "cpfkit-run"
FIGURE_FORMATS = ("png", "svg", "pdf")

DESCRIPTION = f"""\
Run the whole design of a scenario (default: the built-in Section IV scenario)
and write to --out (default ./{DEFAULT_OUT}):
  report.md, report.html  the report, verdict first (the HTML is self-contained)
  summary.json            the claims (as cpfkit verify --format json), the eigen
                          report (as cpfkit eigen --format json), the simulation
                          summary (as cpfkit simulate), the files, stage times
  figures/                Figs. 4-5 of the paper, V and V2, F and N, eigenvalues
  c/                      the generated C package (make -C c)
  trajectory.csv          the simulated trajectory (columns as cpfkit simulate)
  fleet.gif               with --animate
All stages use the scenario's law (gains.sigma, gains.delta), or that of
--sigma and --delta: the claims are checked for it, the C is built from it.
Stages: 1 the claims (in worker processes, beside the others), 2 the
eigen-analysis of the graph, gains a, b and radii (exact certificate, link
failures), 3 the C package, 4 the simulation with that C, 5 the figures,
6 the report.
Exit 0 when all claims hold, a globally reachable vertex exists, (17) holds,
the simulation converged (every error below 1e-3 from the settling time to the
end, which leaves at least the last 10 % of the horizon) and no speed
reached v = 0; 1 when a condition fails (the report names it); 2 for bad
input, with nothing written. A non-empty --out is replaced only with --force.
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``run`` subcommand to ``subparsers``."""
    from cpfkit.cli import options
    from cpfkit.cli.main import CONVENTIONS

    p = subparsers.add_parser("run", help="the whole design: proofs, eigen-analysis, C, "
                                          "simulation, figures and report",
                              description=DESCRIPTION, epilog=CONVENTIONS,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    options.add_scenario(p)
    options.add_out(p, default=DEFAULT_OUT)
    options.add_force(p)
    options.add_format(p, what="the summary on stdout")
    p.add_argument("--figure-format", choices=FIGURE_FORMATS, default="png",
                   help="format of the figure files (default: png)")
    p.add_argument("--animate", action="store_true", help="also write fleet.gif")
    p.add_argument("--jobs", type=int, metavar="N",
                   help="worker processes for the claims (default: one per CPU)")
    options.add_law(p)
    p.set_defaults(run=run)


def _stage_line(stage: str, seconds: float | None, detail: str) -> None:
    shown = "started" if seconds is None else f"{seconds:6.2f} s"
    print(f"  {stage:<9} {shown:>9}  {detail}", file=sys.stderr, flush=True)


def _steps(done: int, total: int) -> None:
    print(f"\r  simulate: {done}/{total} steps ({100 * done // total}%)", end="",
          file=sys.stderr, flush=True)
    if done == total:
        print("\r" + " " * 60 + "\r", end="", file=sys.stderr, flush=True)


def run(args: argparse.Namespace) -> int:
    """Run ``cpfkit run`` and return its exit code."""
    from cpfkit.cli.options import check_jobs, check_simulation_size, scenario_of
    from cpfkit.reports.run import run as run_design

    jobs = default_jobs() if check_jobs(args.jobs) is None else args.jobs
    scenario = scenario_of(args)
    check_simulation_size(scenario.steps, scenario.n)
    print(f"cpfkit run: {args.scenario or 'the built-in Section IV scenario'} -> {args.out}",
          file=sys.stderr)
    result = run_design(scenario, args.out, force=args.force, figure_format=args.figure_format,
                 animate=args.animate, jobs=jobs, on_stage=_stage_line,
                 on_steps=_steps if sys.stderr.isatty() else None)
    if args.format == "json":
        print(json.dumps(result.summary(), indent=2, allow_nan=False))
    else:
        print(f"verdict: {result.verdict}")
        print(f"report: {result.out / 'report.html'} (also report.md, summary.json, "
              f"figures/, c/) in {result.stage_seconds['total']:.1f} s")
    return result.exit_code
