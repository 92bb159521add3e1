"""``cpfkit montecarlo``: many random starts of a scenario on Dask, and the replay of one.

It parses and range-checks the options, calls :func:`cpfkit.reports.montecarlo.montecarlo`
(or :func:`~cpfkit.reports.montecarlo.replay`), shows the progress on stderr and
prints the report on stdout. Exit 0 when every run whose speed kept its sign
converged and V2 was non-increasing wherever sign(v) was constant; 1
otherwise, listing the failing runs; 2 for bad input (nothing is written).
"""

from __future__ import annotations

import argparse
import json
import sys

__all__ = ["MAX_RUNS", "register", "run"]

#: Most --runs (:data:`cpfkit.limits.MAX_RUNS`; a copy, so that the parser imports nothing).
MAX_RUNS = 1_000_000
#: ``--kernel`` choices: a copy of :data:`cpfkit.simulation.campaign.KERNEL_CHOICES` (a test
#: ties them), so that building the parser imports no numeric library.
KERNEL_CHOICES = ("scalar", "generic", "avx2", "avx512", "auto")

DESCRIPTION = """\
Run N random starts of a scenario (default: the built-in Section IV one) and
check Propositions 1 and 2 on each. Run k draws from numpy's
default_rng([seed, k]) alone: every robot's abscissa s, its position within
distance D of its path point at s, its heading in (-pi, pi], its speed in
[v_min, v_max], its yaw rate r, and optionally gains and dropped links; the
ranges are the [montecarlo] table of the scenario (see the README). The runs
are integrated by the generated C, in batches on Dask workers: a LocalCluster
of --workers processes (default: one per core), or an existing cluster at
--scheduler. The results do not depend on either.
Each run records: converged (every error below the tolerance, 1e-3 by
default, for the last T_hold s), the settling time, peak |F| and |N|, the
v = 0 crossings, whether V2 and V of (5) were non-increasing on every step
where sign(v) was constant (psi_e wraps and, for the paper's sigma, y_e sign
changes left out), and its wall time. A run stops early once its errors have
stayed below the tolerance for T_hold.
Writes to --out: runs.csv (one row per run, identical for any --workers or
--scheduler), timings.csv, summary.json, worst_run.csv and figures/.
--replay K re-runs run K alone and writes its runs.csv row, trajectory.csv,
summary.json and figures, with the campaign's numbers.
Exit 0 when every run whose speed kept its sign converged and V2 was
monotone; 1 otherwise (the failing run ids are listed); 2 for bad input.
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``montecarlo`` subcommand to ``subparsers``."""
    from cpfkit.cli import options
    from cpfkit.cli.main import CONVENTIONS

    p = subparsers.add_parser("montecarlo", help="random starts on Dask: convergence, V2, "
                                                 "settling and effort over many runs",
                              description=DESCRIPTION, epilog=CONVENTIONS,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    options.add_scenario(p)
    p.add_argument("--runs", type=int, metavar="N",
                   help=f"number of runs, 1 .. {MAX_RUNS} (required unless --replay)")
    p.add_argument("--seed", type=int, required=True, metavar="S",
                   help="campaign seed, 0 .. 2^32 - 1")
    engine = p.add_mutually_exclusive_group()
    engine.add_argument("--scheduler", metavar="ADDRESS",
                        help="address of an existing Dask scheduler, tcp://host:port")
    engine.add_argument("--workers", type=int, metavar="W",
                        help="worker processes of the local cluster (default: one per core)")
    options.add_out(p)
    options.add_force(p)
    options.add_format(p)
    p.add_argument("--replay", type=int, metavar="RUN",
                   help="re-run run RUN of the campaign alone and write its trajectory")
    p.add_argument("--kernel", choices=KERNEL_CHOICES, default="auto",
                   help="what integrates the runs: the scalar C one run at a time, or a "
                        "batched kernel W runs at a time (generic W = 4, avx2 W = 4, "
                        "avx512 W = 8); auto (default) is the widest this CPU runs (with "
                        "--scheduler, the widest every worker runs), scalar for curve paths. "
                        "Outcomes are the same whatever the kernel, and --replay reproduces a "
                        "run's numbers with the campaign's kernel, which the summary names")
    options.add_law(p)
    p.set_defaults(run=run)


def _progress(done: int, total: int, failures: int) -> None:
    text = f"montecarlo: {done}/{total} runs ({100 * done // total}%), {failures} failed"
    if sys.stderr.isatty():
        print(f"\r{text}", end="\n" if done == total else "", file=sys.stderr, flush=True)
    else:
        step = max(1, total // 10)
        if done == total or done // step != (done - 1) // step:
            print(text, file=sys.stderr, flush=True)


def run(args: argparse.Namespace) -> int:
    """Run ``cpfkit montecarlo`` and return its exit code."""
    from cpfkit.cli.options import (
        ArgumentError,
        check_seed,
        check_simulation_size,
        check_workers,
        scenario_of,
    )

    seed = check_seed(args.seed)
    check_workers(args.workers)
    if args.runs is not None and not 1 <= args.runs <= MAX_RUNS:
        raise ArgumentError(f"--runs must be between 1 and {MAX_RUNS} (limits.MAX_RUNS), "
                            f"got {args.runs}")
    if args.replay is None and args.runs is None:
        raise ArgumentError("--runs is required (or --replay RUN)")
    if args.replay is not None:
        high = (args.runs if args.runs is not None else MAX_RUNS) - 1
        if not 0 <= args.replay <= high:
            raise ArgumentError(f"--replay must be a run id between 0 and {high}, "
                                f"got {args.replay}")
    if args.scheduler is not None:
        from cpfkit.simulation.campaign import check_address

        check_address(args.scheduler)
    scenario = scenario_of(args)
    scenario.campaign.check_horizon(scenario.duration)
    check_simulation_size(scenario.steps, scenario.n)  # each worker holds one run's samples
    if args.replay is not None:
        return _replay(args, scenario, seed)
    from cpfkit.reports.campaign import format_campaign
    from cpfkit.reports.montecarlo import montecarlo

    source = args.scenario or "the built-in Section IV scenario"
    print(f"cpfkit montecarlo: {args.runs} runs of {source}, seed {seed} -> {args.out}",
          file=sys.stderr)
    result, summary = montecarlo(scenario, args.runs, seed, args.out, force=args.force,
                                 workers=args.workers, scheduler=args.scheduler,
                                 progress=_progress, kernel=args.kernel)
    if args.format == "json":
        print(json.dumps(summary, indent=2, sort_keys=True, allow_nan=False))
    else:
        print(format_campaign(summary))
        print(f"wrote {args.out}/runs.csv, summary.json, timings.csv, worst_run.csv, figures/")
    return 0 if result.passed else 1


def _replay(args: argparse.Namespace, scenario: object, seed: int) -> int:
    from cpfkit.reports.montecarlo import replay

    done = replay(scenario, seed, args.replay, args.out, force=args.force,  # type: ignore[arg-type]
                  kernel=args.kernel)
    if args.format == "json":
        print(json.dumps(done.summary, indent=2, sort_keys=True, allow_nan=False))
    else:
        r = done.record
        settled = "not settled" if r.settling_time is None else f"settled at {r.settling_time:g} s"
        print(f"run {r.run}: {r.outcome} ({done.summary['outcome_text']}); {settled}, stopped "
              f"at {r.stop_time:g} s; peak |F| {r.peak_F:.6g}, |N| {r.peak_N:.6g}; "
              f"{r.crossings} v = 0 crossings; V2 monotone: {r.v2_monotone}")
        print(f"runs.csv row: {done.row}")
        print(f"wrote {args.out}/runs.csv, trajectory.csv, summary.json, figures/")
    return 1 if done.failed else 0
