"""``cpfkit codegen``: write the standalone C package of the controller and a scenario."""

from __future__ import annotations

import argparse
import json
import sys
from importlib import resources

__all__ = ["PRECISIONS", "board_choices", "register", "run"]

#: ``--precision`` choices (those of :data:`cpfkit.codegen.package.PRECISIONS`; the library
#: is imported only when the command runs, so that ``cpfkit --help`` stays fast).
PRECISIONS = ("double", "float")


def board_choices() -> tuple[str, ...]:
    """``--board`` choices: the stems of the board descriptions ``cpfkit/codegen/boards/*.toml``
    (:func:`cpfkit.codegen.board.board_names`, read here without importing the library)."""
    folder = resources.files("cpfkit").joinpath("codegen", "boards")
    return tuple(sorted(p.name[:-len(".toml")] for p in folder.iterdir()
                        if p.name.endswith(".toml")))

DESCRIPTION = """\
Generate C99 code of the controller (Proposition 1 with the coordination law,
eqs. 3, 4, 8, 9, 18) with CasADi and write a standalone package to --out:
cpf_gen.c/.h (generated), cpf.h/cpf.c (struct-based API and the RK4 fleet
integrator), cpf_config.h, cpf_scenario.c/.h (the scenario), main.c (example
simulator writing CSV), Makefile and CMakeLists.txt. Build with `make` or
`cmake`; it needs only libm and allocates nothing on the heap.
The controller is built for one law, baked into the code: the paper's sigma
or the smooth one (--sigma, --delta; default: the scenario's gains.sigma and
gains.delta). cpf_config.h (CPF_SIGMA, CPF_SIGMA_DELTA), cpf_version() and
the comment at the top of every file name it.
The same inputs give byte-identical files; each begins with a comment naming
cpfkit, CasADi, the law and the sha256 of the inputs.
--board mps2-an386 adds board/: a self-checking firmware for the board (a
Cortex-M4F; use it with --precision float). Its harness calls cpf_controller()
at 1200 fixed inputs (random ones on lines and circles, and the edges y_e = 0,
psi_e = sigma, |y_e| up to 1e6 m on a heading-0 line and up to 1e3 m off lines
of any heading, psi_e next to +-pi) and compares F, N and s_dot
with the CasADi controller evaluated in double at the same inputs when the
package was generated (embedded as constant arrays): error |c - ref| /
max(|ref|, 1) against the bound 1e-3 (float) or 1e-12 (double); it prints the
largest errors, the worst input and PASS or FAIL through semihosting, and exits
with 0 or 1. `make -C DIR board` builds it (arm-none-eabi-gcc with newlib: the
Debian packages gcc-arm-none-eabi and libnewlib-arm-none-eabi), `make -C DIR
qemu` runs it under qemu-system-arm -M mps2-an386 (package qemu-system-arm),
and `make -C DIR icount` counts the instructions per controller call. Boards
are for lines and circles (not curve paths).
Exit 0 on success, 2 for bad input (scenario, --delta, --board with curve
paths, existing --out without --force).
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``codegen`` subcommand to ``subparsers``."""
    from cpfkit.cli import options
    from cpfkit.cli.main import CONVENTIONS

    p = subparsers.add_parser("codegen", help="generate the C package of the controller",
                              description=DESCRIPTION, epilog=CONVENTIONS,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    options.add_scenario(p)
    options.add_out(p)
    p.add_argument("--precision", choices=PRECISIONS, default="double",
                   help="arithmetic of the generated code (default: double); float uses "
                        "float literals and sinf, cosf, atan2f, sqrtf, hypotf, ... throughout")
    p.add_argument("--board", choices=board_choices(), default=None,
                   help="also write board/, a self-checking firmware of the controller for "
                        "this board, run by make -C DIR qemu (see above)")
    options.add_force(p)
    options.add_format(p)
    options.add_law(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run ``cpfkit codegen`` and return its exit code."""
    from cpfkit.cli.options import scenario_of
    from cpfkit.codegen.package import generate_package, write_package
    from cpfkit.reports.output import atomic_directory
    from cpfkit.symbolic.control_law import law_label, law_options

    scenario = scenario_of(args)
    with atomic_directory(args.out, force=args.force) as tmp:
        package = generate_package(scenario, args.precision, board=args.board)
        write_package(package, tmp)
    if args.board and args.precision == "double":
        print(f"cpfkit codegen: note: --board {args.board} with --precision double: on a "
              "single-precision FPU (a Cortex-M4F's) the controller runs in software double; "
              "--precision float uses the FPU", file=sys.stderr)
    report = {"out": str(args.out), "files": list(package.files), "bytes": package.size,
              "precision": package.precision, "law": law_options(package.law),
              "generator": package.generator, "input_sha256": package.input_hash,
              "scenario": scenario.name, "board": args.board}
    if args.format == "json":
        print(json.dumps(report, indent=2))
    else:
        print(f"wrote {len(package.files)} files ({package.size} bytes, precision "
              f"{package.precision}) to {args.out}\nlaw: {law_label(package.law)}\n"
              f"{package.generator}; inputs sha256 {package.input_hash}\n"
              f"build: make -C {args.out}  (or cmake -S {args.out} -B build)")
        if args.board:
            print(f"board {args.board}: make -C {args.out} board (firmware), "
                  f"make -C {args.out} qemu (its check under QEMU), "
                  f"make -C {args.out} icount (instructions per call)")
    return 0
