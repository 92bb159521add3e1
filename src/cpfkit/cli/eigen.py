"""``cpfkit eigen``: eigen-analysis of a communication graph and coordination gains.

It parses the graph and the gains, calls :func:`cpfkit.coordination.eigen_report`,
formats the report and (optionally) writes the plot. Exit 0 when a globally
reachable vertex exists and (17) holds, 1 when not, 2 for bad input.
"""

from __future__ import annotations

import argparse
import math

from cpfkit.errors import CpfkitError

__all__ = ["register", "run"]

USAGE = ('cpfkit eigen (--edges "1:2,2:3,3:1" | --laplacian "[[1,-1,0],[0,1,-1],[-1,0,1]]" | '
         "--graph FILE) -a A -b B [--radii 2,3,4] [--exact] [--link-failures] "
         "[--target-rate ALPHA] [--format text|json|markdown] [--plot FILE.png]")

GRAPH_FILES = """\
graph files (--graph FILE.json or FILE.toml), one of:
  {"n": 4, "edges": [[1, 2], [2, 3, 0.5]]}   pairs [i, j] or triples [i, j, w]; n optional
  {"adjacency": [[0, 1], [0, 0]]}            A[i][j] = w for edge [i, j]
  {"laplacian": [[1, -1], [0, 0]]}           L = D - A, rows sum to 0
  (TOML: n = 4 / edges = [[1, 2], [2, 3]]; an optional "description" string)
self-loops [i, i] are rejected (a vehicle does not receive from itself).
numbers are read exactly (decimals, p/q in strings), so --exact sees what was written.
"""

PLOT_FORMATS = (".png", ".pdf", ".svg")
#: ``--format`` choices (those of :func:`cpfkit.reports.eigen.format_eigen_report`).
EIGEN_FORMATS = ("text", "json", "markdown")


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``eigen`` subcommand to ``subparsers``."""
    from cpfkit.cli import options
    from cpfkit.cli.main import CONVENTIONS

    p = subparsers.add_parser(
        "eigen", help="eigen-analysis of the coordination loop (Proposition 2)",
        usage=USAGE,
        description="Report the Laplacian spectrum, globally reachable vertices, both sides of "
                    "condition (17), b_max, a_min, the eigenvalues of A_cl (20), its Hurwitz "
                    "verdict and spectral abscissa. Exit 0 when a globally reachable vertex "
                    "exists and (17) holds, 1 when not, 2 for bad input.",
        epilog=CONVENTIONS + GRAPH_FILES, formatter_class=argparse.RawDescriptionHelpFormatter)
    source = p.add_mutually_exclusive_group(required=True)
    source.add_argument("--edges", metavar="I:J,...",
                        help='edge list "1:2,2:3,3:1" (i:j = i receives from j; i:j:w weighted)')
    source.add_argument("--laplacian", metavar="MATRIX",
                        help='Laplacian as a JSON matrix "[[1,-1],[0,0]]"')
    source.add_argument("--graph", metavar="FILE", help="graph file (.json or .toml)")
    p.add_argument("-a", required=True, metavar="A", help="gain a > 0 (e.g. 2, 0.5, 1/3)")
    p.add_argument("-b", required=True, metavar="B", help="gain b > 0")
    p.add_argument("--radii", metavar="R1,R2,...",
                   help="path radii R_i > 0 (default 1; they do not change the eigenvalues)")
    p.add_argument("--exact", action="store_true",
                   help="add an exact Routh-Hurwitz certificate (rational arithmetic, n <= 64)")
    p.add_argument("--link-failures", action="store_true",
                   help="analyse the loss of each single edge and list the critical links")
    p.add_argument("--target-rate", metavar="ALPHA", type=float,
                   help="report the range of b that puts every eigenvalue of A_cl left of "
                        "-ALPHA for the given a (ALPHA > 0, 1/s; claim C5)")
    options.add_format(p, EIGEN_FORMATS)
    p.add_argument("--plot", metavar="FILE.png",
                   help="write the eigenvalue / abscissa plot (.png, .pdf or .svg)")
    options.add_force(p, "an existing --plot file")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run ``cpfkit eigen`` and return its exit code."""
    from cpfkit.coordination.analysis import eigen_report
    from cpfkit.coordination.gains import CoordinationGains
    from cpfkit.coordination.radii import parse_radii
    from cpfkit.graph.io import load_graph, parse_edges, parse_laplacian
    from cpfkit.reports.eigen import format_eigen_report
    from cpfkit.reports.output import atomic_file, file_target

    plot = file_target(args.plot, "--plot", PLOT_FORMATS, args.force) if args.plot else None
    if args.edges is not None:
        graph = parse_edges(args.edges)
    elif args.laplacian is not None:
        graph = parse_laplacian(args.laplacian)
    else:
        graph = load_graph(args.graph)
    gains = CoordinationGains.parse(args.a, args.b)
    radii = parse_radii(args.radii, graph.n) if args.radii is not None else None
    if args.target_rate is not None and not (math.isfinite(args.target_rate)
                                             and args.target_rate > 0):
        raise CpfkitError(f"--target-rate must be finite and > 0, got {args.target_rate!r}")
    report = eigen_report(graph, gains.a_exact, gains.b_exact, radii=radii, exact=args.exact,
                          link_failures=args.link_failures, target_rate=args.target_rate)
    print(format_eigen_report(report, args.format))
    if plot is not None:
        from cpfkit.reports.eigen_plot import plot_eigen_report

        figure = plot_eigen_report(report).figure
        with atomic_file(plot, "--plot", args.force) as tmp:
            figure.savefig(tmp, format=plot.suffix[1:].lower())
    return 0 if report.coordinated else 1
