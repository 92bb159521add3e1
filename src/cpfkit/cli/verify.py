"""``cpfkit verify``: check the paper's claims and print their results."""

from __future__ import annotations

import argparse

from cpfkit.symbolic.gains import Gains
from cpfkit.verification.registry import VerifyContext, default_jobs

__all__ = ["register", "run"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``verify`` subcommand to ``subparsers``."""
    from cpfkit.cli import options
    from cpfkit.cli.main import CONVENTIONS

    p = subparsers.add_parser(
        "verify", help="prove and check the paper's stability claims",
        description="Check each registered claim: exact claims are reduced to 0 by sympy "
                    "with symbolic gains; sampled claims evaluate CasADi at random states "
                    "with the given gains. The claims are checked for one law: the paper's "
                    "sigma (default) or the smooth one (--sigma smooth, --delta); the "
                    "output names it (the first text line; sigma and delta in each JSON "
                    "object). Exit 0 when all hold, 1 when one fails, 2 for bad arguments.",
        epilog=CONVENTIONS, formatter_class=argparse.RawDescriptionHelpFormatter)
    options.add_format(p)
    p.add_argument("--claim", nargs="+", metavar="ID", dest="claims",
                   help="check only these claim ids (default: all)")
    defaults = Gains()
    for name in ("k1", "k2", "k3", "k4", "eps0"):
        p.add_argument(f"--{name}", type=float, default=getattr(defaults, name),
                       help=f"gain {name} of sampled checks (default: {getattr(defaults, name)})")
    p.add_argument("--samples", type=int, default=10_000,
                   help="random states per sampled check (default: 10000; 10000 to 1000000)")
    p.add_argument("--seed", type=int, default=VerifyContext.seed,
                   help="random seed of sampled checks (0 to 2**32 - 1)")
    p.add_argument("--jobs", type=int, metavar="N",
                   help="worker processes that check claims side by side (default: one per "
                        "CPU; 1 checks them in this process); the results do not depend on it")
    options.add_law(p, from_scenario=False)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run ``cpfkit verify`` and return its exit code."""
    from cpfkit.cli.options import check_jobs, check_samples, check_seed, law_of
    from cpfkit.reports.verification import format_claims
    from cpfkit.verification.registry import run_claims

    check_samples(args.samples)
    check_seed(args.seed)
    check_jobs(args.jobs)
    gains = Gains(k1=args.k1, k2=args.k2, k3=args.k3, k4=args.k4, eps0=args.eps0)
    law = law_of(args, gains)
    jobs = default_jobs() if args.jobs is None else args.jobs
    results = run_claims(args.claims, VerifyContext(gains=gains, law=law, samples=args.samples,
                                                    seed=args.seed), jobs=jobs)
    print(format_claims(results, args.format, law))
    return 0 if all(r.passed for r in results) else 1
