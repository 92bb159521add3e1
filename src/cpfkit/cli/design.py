"""``cpfkit design``: gains for the rates, within bounds and actuator limits, then measured.

It parses the options, calls :func:`cpfkit.reports.design.design`, prints the
report and writes the designed scenario. Exit 0 when the design meets the target
(without one: always, since every admissible gain converges), 1 when no design
within the bounds does (with the best rates reachable), 2 for bad input.
"""

from __future__ import annotations

import argparse
import sys

from cpfkit.errors import DesignError

__all__ = ["DEFAULT_A_MAX", "DEFAULT_B_MAX", "DEFAULT_K_MAX", "DEFAULT_K_MIN", "register", "run"]

#: Defaults of the bounds: copies of the library's (:mod:`cpfkit.coordination.design`,
#: :mod:`cpfkit.symbolic.path_design`; a test ties them), so that building the parser
#: imports neither CasADi nor sympy.
DEFAULT_A_MAX = 10.0
DEFAULT_B_MAX = 10.0
DEFAULT_K_MIN = 0.1
DEFAULT_K_MAX = 10.0

USAGE = ("cpfkit design [--scenario FILE] [--target-rate ALPHA] [--a-max A] [--b-max B] "
         "[--force-max F] [--torque-max N] [--k-min K] [--k-max K] [--k2-max K2] "
         "[--eps0 E | --eps0 LO:HI] [--out FILE.toml] [--force] [--no-measure] "
         "[--format text|json]")

DESCRIPTION = """\
Choose the gains of a scenario for its convergence rates, and check them.

Coordination gains a, b: the rate of A_cl (20) is -max Re(lambda) over -a and the
roots of lambda^2 + a lambda + b mu, mu in sigma(L11) (claims C2, C5). A real
spectrum has a closed form, the proved optimum (critical damping: a = 2 alpha,
b = alpha^2/mu_min); a complex one is solved by CasADi's nlpsol (IPOPT) on the
exact conditions of C5, from 8 points of a grid of (a, b) (its best local maxima),
keeping the best. Path-following gains k1..k4, eps0: the local rate of each
robot's loop, linearised at the path at its speed R_i v_L and curvature (claim
L1), by IPOPT with the shifted characteristic polynomial written as a product of
quadratics with coefficients >= 0 (the Hurwitz condition, regular where
eigenvalues meet), from the scenario's gains and the 12 fastest points of a
4096-point Sobol sample of the box. Every result is re-evaluated from the
eigenvalues. The report's "search" lines (--format json: "search") say how many
local solves reached the best and what the sample alone reached: a multistart
local method, not a proof of the global optimum.

Without --target-rate both rates are made as fast as the bounds allow, except
that the faster loop is given the least gain for 1.25 times the slower one's best
rate (the errors decay at the slower rate anyway). With --target-rate ALPHA each
loop meets ALPHA with the least gain: the point nearest 0 in gains scaled by
their bounds. Actuator limits: --force-max caps the force a unit error
xi_i - xi_j = 1 on each link asks, b R_i d_i (d_i the out-degree); --torque-max
caps each |dN/dz| of the linearised loop, the torque a unit error in x_e, y_e [m],
psi_e [rad] or r [rad/s] asks.

Then one simulation of the designed scenario (generated C, long enough for the
slowest predicted rate) measures each rate: the slope of the tail of each
error, from 1e-3 of its peak to its floor, against the prediction.

Exit 0 when the design meets the target, 1 when no design within the bounds
can (the report gives the best rates reachable; nothing is written), 2 for bad
input (a target <= 0, bounds that admit no gain, a graph without a globally
reachable vertex: then 0 is a repeated eigenvalue of L and no gain makes a rate).
--out writes the scenario file with the chosen gains (the input's text, only the
[gains] values changed); an existing file is replaced only with --force.
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``design`` subcommand to ``subparsers``."""
    from cpfkit.cli import options
    from cpfkit.cli.main import CONVENTIONS

    p = subparsers.add_parser("design", help="choose the gains for the convergence rates, "
                                             "then measure them",
                              usage=USAGE, description=DESCRIPTION, epilog=CONVENTIONS,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    options.add_scenario(p)
    p.add_argument("--target-rate", type=float, metavar="ALPHA",
                   help="every error must decay at >= ALPHA [1/s], with the least gain "
                        "(default: as fast as the bounds allow)")
    p.add_argument("--a-max", type=float, default=DEFAULT_A_MAX, metavar="A",
                   help=f"upper bound of a [1/s] (default {DEFAULT_A_MAX:g})")
    p.add_argument("--b-max", type=float, default=DEFAULT_B_MAX, metavar="B",
                   help=f"upper bound of b (default {DEFAULT_B_MAX:g})")
    p.add_argument("--force-max", type=float, metavar="F",
                   help="most force [N] a unit coordination error on every link may ask: "
                        "b R_i d_i <= F")
    p.add_argument("--torque-max", type=float, metavar="N",
                   help="most torque [N m] a unit path-following error may ask: "
                        "|dN/dz_j| <= N")
    p.add_argument("--k-min", type=float, default=DEFAULT_K_MIN, metavar="K",
                   help=f"lower bound of k1..k4 (default {DEFAULT_K_MIN:g}: a loop gain near 0 "
                        "leaves that loop's own error slow far from the path)")
    p.add_argument("--k-max", type=float, default=DEFAULT_K_MAX, metavar="K",
                   help=f"upper bound of k1, k3, k4 [1/s] (default {DEFAULT_K_MAX:g})")
    p.add_argument("--k2-max", type=float, default=1.0, metavar="K2",
                   help="upper bound of k2, <= 1 (default 1; far from the path the approach "
                        "angle is asin(k2))")
    p.add_argument("--eps0", metavar="E|LO:HI",
                   help="eps0 [m] fixed at E, or free in [LO, HI] (default: fixed at the "
                        "scenario's)")
    options.add_out_file(p, "FILE.toml", "the scenario with the chosen gains, when the design "
                                         "meets the target")
    options.add_force(p, "an existing --out file")
    p.add_argument("--no-measure", action="store_true",
                   help="skip the measuring simulation")
    options.add_format(p)
    p.set_defaults(run=run)


def _eps0(text: str | None, scenario_eps0: float) -> tuple[float, float]:
    if text is None:
        return (scenario_eps0, scenario_eps0)
    parts = text.split(":")
    try:
        values = [float(x) for x in parts]
    except ValueError:
        raise DesignError(f"--eps0 must be a number E or a range LO:HI [m], got {text!r}") \
            from None
    if len(values) == 1:
        return (values[0], values[0])
    if len(values) != 2:
        raise DesignError(f"--eps0 must be a number E or a range LO:HI [m], got {text!r}")
    return (values[0], values[1])


def run(args: argparse.Namespace) -> int:
    """Run ``cpfkit design`` and return its exit code."""
    from cpfkit.coordination.design import CoordinationBounds
    from cpfkit.reports.design import design
    from cpfkit.reports.design_text import format_design
    from cpfkit.reports.output import atomic_file, file_target
    from cpfkit.simulation.scenario import parse_scenario_text, scenario_source
    from cpfkit.symbolic.path_design import PathFollowingBounds, check_target

    check_target(args.target_rate)
    out = file_target(args.out, "--out", (".toml",), args.force) if args.out else None
    text, name = scenario_source(args.scenario)
    scenario = parse_scenario_text(text, name)
    coordination = CoordinationBounds(args.a_max, args.b_max, args.force_max)
    path = PathFollowingBounds(k_min=args.k_min, k_max=args.k_max, k2_max=args.k2_max,
                               eps0=_eps0(args.eps0, scenario.gains.eps0),
                               torque_max=args.torque_max)
    result = design(scenario, text, target=args.target_rate, coordination_bounds=coordination,
                    path_bounds=path, measure=not args.no_measure)
    print(format_design(result, args.format))
    if out is not None:
        if result.met:
            with atomic_file(out, "--out", args.force) as tmp:
                with open(tmp, "w", encoding="utf-8") as stream:
                    stream.write(result.text)
            print(f"wrote {out}", file=sys.stderr)
        else:
            print(f"--out {str(out)!r}: nothing written, no design meets the target",
                  file=sys.stderr)
    return result.exit_code
