"""``cpfkit simulate``: run a scenario with fixed-step RK4 and write its trajectory."""

from __future__ import annotations

import argparse
import json
import sys

__all__ = ["BACKENDS", "register", "run"]

#: ``--backend`` choices (those of :data:`cpfkit.simulation.simulate.BACKENDS`; the library
#: is imported only when the command runs).
BACKENDS = ("c", "casadi")

DESCRIPTION = """\
Simulate a scenario (default: the built-in Section IV scenario) with
fixed-step classical RK4 of the coupled fleet, and write to --out:
  trajectory.csv  columns t, then for each robot i (1-based)
                  x_i, y_i, psi_i, v_i, r_i, s_i, tau_i, xi_i, xe_i, ye_i, psie_i, F_i, N_i
  summary.json    final errors, crossings of v = 0, wall time.
--backend c (default) compiles the generated C once (cached by hash in
$CPFKIT_CACHE_DIR or ~/.cache/cpfkit) and runs it; --backend casadi runs the
same functions in CasADi (the reference). Both use the scenario's law
(gains.sigma, gains.delta), or that of --sigma and --delta.
Exit 0 on success, 1 if some speed reached v = 0 (sign(v) makes sigma jump:
outside Proposition 1; the files are still written), 2 for bad input.
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``simulate`` subcommand to ``subparsers``."""
    from cpfkit.cli import options
    from cpfkit.cli.main import CONVENTIONS

    p = subparsers.add_parser("simulate", help="simulate a scenario with fixed-step RK4",
                              description=DESCRIPTION, epilog=CONVENTIONS,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    options.add_scenario(p)
    p.add_argument("--backend", choices=BACKENDS, default="c",
                   help="integrator: generated C or CasADi (default: c)")
    p.add_argument("--dt", type=float, metavar="DT", help="step [s] (default: the scenario's)")
    p.add_argument("--duration", type=float, metavar="T",
                   help="duration [s] (default: the scenario's)")
    options.add_out(p)
    options.add_force(p)
    options.add_format(p)
    options.add_law(p)
    p.set_defaults(run=run)


def _progress(done: int, total: int) -> None:
    print(f"\rsimulate: {done}/{total} steps ({100 * done // total}%)", end="",
          file=sys.stderr, flush=True)
    if done == total:
        print(file=sys.stderr)


def run(args: argparse.Namespace) -> int:
    """Run ``cpfkit simulate`` and return its exit code."""
    from cpfkit.cli.options import check_simulation_size, scenario_of
    from cpfkit.reports.output import atomic_directory
    from cpfkit.reports.trajectory import (
        format_summary,
        write_summary_json,
        write_trajectory_csv,
    )
    from cpfkit.simulation.simulate import simulate

    scenario = scenario_of(args).with_time(args.dt, args.duration)
    check_simulation_size(scenario.steps, scenario.n)
    long_run = scenario.steps * scenario.n >= 50_000
    with atomic_directory(args.out, force=args.force) as tmp:
        result = simulate(scenario, backend=args.backend,
                          progress=_progress if long_run else None)
        write_trajectory_csv(result, tmp / "trajectory.csv")
        write_summary_json(result, tmp / "summary.json")
    summary = result.summary()
    if args.format == "json":
        print(json.dumps(summary, indent=2, sort_keys=True))
    else:
        print(format_summary(summary))
        print(f"wrote {args.out}/trajectory.csv and {args.out}/summary.json")
    return 1 if result.crossings else 0
