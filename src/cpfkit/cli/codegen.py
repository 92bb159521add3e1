"""``cpfkit codegen``: write the standalone C package of the controller and a scenario."""

from __future__ import annotations

import argparse
import json

__all__ = ["PRECISIONS", "register", "run"]

#: ``--precision`` choices (those of :data:`cpfkit.codegen.package.PRECISIONS`; the library
#: is imported only when the command runs, so that ``cpfkit --help`` stays fast).
PRECISIONS = ("double", "float")

DESCRIPTION = """\
Generate C99 code of the controller (Proposition 1 with the coordination law,
eqs. 3, 4, 8, 9, 18) with CasADi and write a standalone package to --out:
cpf_gen.c/.h (generated), cpf.h/cpf.c (struct-based API and the RK4 fleet
integrator), cpf_config.h, cpf_scenario.c/.h (the scenario), main.c (example
simulator writing CSV), Makefile and CMakeLists.txt. Build with `make` or
`cmake`; it needs only libm and allocates nothing on the heap.
The same inputs give byte-identical files; each begins with a comment naming
cpfkit, CasADi and the sha256 of the inputs.
Exit 0 on success, 2 for bad input (scenario, existing --out without --force).
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``codegen`` subcommand to ``subparsers``."""
    from cpfkit.cli.main import CONVENTIONS

    p = subparsers.add_parser("codegen", help="generate the C package of the controller",
                              description=DESCRIPTION, epilog=CONVENTIONS,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", metavar="FILE",
                   help="scenario TOML file (default: the built-in Section IV scenario)")
    p.add_argument("--out", metavar="DIR", required=True,
                   help="output directory (created; a non-empty one needs --force)")
    p.add_argument("--precision", choices=PRECISIONS, default="double",
                   help="arithmetic of the generated code (default: double); float uses "
                        "float literals and sinf, cosf, atan2f, sqrtf, ... throughout")
    p.add_argument("--force", action="store_true",
                   help="replace a non-empty output directory")
    p.add_argument("--format", choices=("text", "json"), default="text",
                   help="format of the report on stdout (default: text)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run ``cpfkit codegen`` and return its exit code."""
    from cpfkit.codegen.package import generate_package, write_package
    from cpfkit.reports.output import atomic_directory
    from cpfkit.simulation.scenario import load_scenario

    scenario = load_scenario(args.scenario)
    with atomic_directory(args.out, force=args.force) as tmp:
        package = generate_package(scenario.fleet_data(), args.precision)
        write_package(package, tmp)
    report = {"out": str(args.out), "files": list(package.files), "bytes": package.size,
              "precision": package.precision, "generator": package.generator,
              "input_sha256": package.input_hash, "scenario": scenario.name}
    if args.format == "json":
        print(json.dumps(report, indent=2))
    else:
        print(f"wrote {len(package.files)} files ({package.size} bytes, precision "
              f"{package.precision}) to {args.out}\n{package.generator}; inputs sha256 "
              f"{package.input_hash}\nbuild: make -C {args.out}  (or cmake -S {args.out} -B build)")
    return 0
