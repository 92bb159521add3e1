"""The ``cpfkit`` command: parses arguments and dispatches to one module per subcommand.

Each subcommand module exposes ``register(subparsers)`` and ``run(args) -> int``.
Exit codes: 0 the checked condition holds, 1 it fails, 2 bad input, 130 after
SIGINT (Ctrl-C), 143 after SIGTERM. A :class:`~cpfkit.errors.CpfkitError`
becomes a one-line message and exit code 2, never a traceback; a signal, one
line after the temporary files and worker processes are removed.
"""

from __future__ import annotations

import argparse
import signal
import sys
from collections.abc import Sequence
from importlib import import_module

from cpfkit import __version__
from cpfkit.errors import CpfkitError

__all__ = ["CONVENTIONS", "EXIT_SIGINT", "EXIT_SIGTERM", "Terminated", "build_parser", "main"]

#: Exit code after Ctrl-C (SIGINT), as a shell reports a process killed by it: 128 + 2.
EXIT_SIGINT = 128 + signal.SIGINT
#: Exit code after SIGTERM: 128 + 15.
EXIT_SIGTERM = 128 + signal.SIGTERM

SUBCOMMANDS = ("verify", "eigen", "codegen", "simulate", "run", "montecarlo", "design")

CONVENTIONS = """\
conventions:
  vehicles are labelled 1..n; an edge "i:j" or [i, j] means vehicle i receives
  xi_j from vehicle j. A[i,j] = 1, D = diag(out-degree), L = D - A, rows of L
  sum to 0. A vertex is globally reachable when every vertex has a directed
  path to it.
  Path frame {T}: x_e along the tangent, y_e to its left, psi_e = psi - psi_T
  wrapped to (-pi, pi]. Circles: c_c = +1/R counter-clockwise, -1/R clockwise,
  xi = s/R; lines: c_c = 0, xi = s. Curves q(tau) (waypoints, bspline,
  composite): psi_T = atan2(y', x'), c_c = (x'y'' - y'x'')/|q'|^3, tau moves at
  s_dot/|q'|; a copy translated by (dx, dy) has R = 1, scaled by c has R = c.
  Units: m, s, rad; m = I = 1.
  The leader speed v_L is the rate of xi (rad/s on circles, m/s on lines).
"""


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``cpfkit`` with every available subcommand."""
    parser = argparse.ArgumentParser(
        prog="cpfkit",
        description="Coordinated path following of wheeled robots: proofs, eigen-analysis, "
                    "C code generation and simulation.",
        epilog=CONVENTIONS,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"cpfkit {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in SUBCOMMANDS:
        try:
            module = import_module(f"cpfkit.cli.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"cpfkit.cli.{name}":
                raise
            continue
        module.register(subparsers)
    return parser


class Terminated(BaseException):
    """SIGTERM arrived: raised in the main thread, so that every ``with`` block cleans up.

    Like :class:`KeyboardInterrupt` it is not an :class:`Exception`, so no
    ``except Exception`` swallows it on the way up.
    """


def _stop(signum: int, frame: object) -> None:
    """Raise KeyboardInterrupt or Terminated once; a repeated signal must not cut the cleanup."""
    _ignore_signals()
    raise KeyboardInterrupt if signum == signal.SIGINT else Terminated


def _ignore_signals() -> None:
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, signal.SIG_IGN)


def _install_handlers() -> dict[int, object]:
    """Install :func:`_stop` for SIGINT and SIGTERM; return the handlers to restore."""
    previous: dict[int, object] = {}
    try:
        for signum in (signal.SIGINT, signal.SIGTERM):
            handler = signal.getsignal(signum)
            if handler is None or (signum == signal.SIGINT and handler is signal.SIG_IGN):
                continue  # a handler not set from Python, or SIGINT ignored: keep it so
            previous[signum] = handler
            signal.signal(signum, _stop)
    except ValueError:  # pragma: no cover - main() called outside the main thread
        pass
    return previous


def _interrupted(command: str, name: str) -> None:
    newline = "\n" if sys.stderr.isatty() else ""  # end a progress line or an echoed ^C
    print(f"{newline}{command}: {name}; stopped, temporary files removed, nothing written",
          file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``cpfkit`` with ``argv`` (``sys.argv[1:]`` by default) and return the exit code.

    SIGINT (Ctrl-C) and SIGTERM end the command cleanly: the temporary files and the
    worker processes are removed on the way out, one line goes to stderr and the exit
    code is :data:`EXIT_SIGINT` (130) or :data:`EXIT_SIGTERM` (143).
    """
    command = "cpfkit"
    previous = _install_handlers()
    try:
        parser = build_parser()
        try:
            args = parser.parse_args(argv)
        except SystemExit as exc:  # argparse: 0 for --help/--version, 2 for bad usage
            return int(exc.code or 0)
        if args.command is None:
            parser.print_help()
            return 2
        command = f"cpfkit {args.command}"
        try:
            return int(args.run(args))
        except CpfkitError as exc:
            print(f"{command}: error: {exc}", file=sys.stderr)
            return 2
        except BrokenPipeError:  # pragma: no cover - e.g. piped into head
            return 0
    except KeyboardInterrupt:
        _interrupted(command, "interrupted (SIGINT)")
        return EXIT_SIGINT
    except Terminated:
        _interrupted(command, "terminated (SIGTERM)")
        return EXIT_SIGTERM
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)  # type: ignore[arg-type]


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
