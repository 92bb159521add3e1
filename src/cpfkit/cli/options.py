"""The options that several subcommands share, each declared once with one help text.

``--scenario``, ``--out``, ``--force``, ``--format`` and the law options
``--sigma``/``--delta`` mean the same in every subcommand that has them
(``verify``, ``eigen``, ``codegen``, ``simulate``, ``run``). The choices are
copies of the library's constants (a test ties them together), so that
building the parser imports neither CasADi nor sympy; :func:`scenario_of` and
:func:`law_of` import the library only when a command runs.
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from cpfkit.errors import CpfkitError

if TYPE_CHECKING:
    from cpfkit.simulation.scenario import Scenario
    from cpfkit.symbolic.control_law import GainsLike, PathFollowingLaw

__all__ = ["DEFAULT_DELTA", "MAX_JOBS", "MAX_SAMPLES", "MAX_SEED", "MAX_SIMULATION_BYTES",
           "MIN_SAMPLES", "REPORT_FORMATS", "SIGMA_KINDS", "SIMULATION_VALUES_PER_ROBOT",
           "ArgumentError", "add_force", "add_format", "add_law", "add_out", "add_out_file",
           "add_scenario",
           "check_jobs", "check_samples", "check_seed", "check_simulation_size", "check_workers",
           "law_of",
           "scenario_of"]

#: ``--sigma`` choices (:data:`cpfkit.symbolic.control_law.SIGMA_KINDS`).
SIGMA_KINDS = ("paper", "smooth")
#: Default ``--delta`` of the smooth sigma (:data:`cpfkit.symbolic.control_law.DEFAULT_DELTA`).
DEFAULT_DELTA = 0.05
#: ``--format`` choices of the reports that have text and JSON forms.
REPORT_FORMATS = ("text", "json")

# ---------------------------------------------------------------- limits of the arguments
#: Fewest ``--samples`` of a sampled claim: fewer would not make the check meaningful.
MIN_SAMPLES = 10_000
#: Most ``--samples`` of a sampled claim: 100 times the default; at this bound the sampled
#: claims V1, A1, D1, C2 take 3.6 min and 470 MB peak in one process (development machine), so
#: more is refused before anything is allocated.
MAX_SAMPLES = 1_000_000
#: Largest ``--seed``: the seeds numpy's generators take are 0 .. 2**32 - 1 here.
MAX_SEED = 2**32 - 1
#: Most ``--jobs`` worker processes: each is a Python interpreter with the claims, CasADi and
#: sympy loaded (120 MB before it checks anything), so 256 of them already need 30 GB.
MAX_JOBS = 256
#: Doubles a simulation keeps per robot and step: the 6 states and 8 outputs (F, N, s_dot,
#: x_e, y_e, psi_e, xi, eta).
SIMULATION_VALUES_PER_ROBOT = 6 + 8
#: Largest memory [bytes] a simulation may need (steps x robots x values x 8 bytes): 2 GiB;
#: a longer or larger run is refused before allocating.
MAX_SIMULATION_BYTES = 2 * 1024**3


class ArgumentError(CpfkitError, ValueError):
    """A command-line argument is out of its range."""


def _integer(name: str, value: int, low: int, high: int, noun: str = "") -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ArgumentError(f"{name} must be an integer, got {value!r}")
    if value < low:
        raise ArgumentError(f"{name} must be {noun}>= {low}, got {value}")
    if value > high:
        raise ArgumentError(f"{name} must be {noun}<= {high}, got {value}")
    return value


def check_seed(value: int) -> int:
    """``--seed`` in ``[0, MAX_SEED]``, else :class:`ArgumentError`."""
    return _integer("--seed", value, 0, MAX_SEED)


def check_samples(value: int) -> int:
    """``--samples`` in ``[MIN_SAMPLES, MAX_SAMPLES]``, else :class:`ArgumentError`."""
    return _integer("--samples", value, MIN_SAMPLES, MAX_SAMPLES)


def check_jobs(value: int | None) -> int | None:
    """``--jobs`` in ``[1, MAX_JOBS]`` (None: the default), else :class:`ArgumentError`."""
    return None if value is None else _integer("--jobs", value, 1, MAX_JOBS, "an integer ")


def check_workers(value: int | None) -> int | None:
    """``--workers`` in ``[1, MAX_JOBS]`` (None: the default), else :class:`ArgumentError`."""
    return None if value is None else _integer("--workers", value, 1, MAX_JOBS, "an integer ")


def check_simulation_size(steps: int, robots: int) -> None:
    """Refuse a simulation that would need more than :data:`MAX_SIMULATION_BYTES`.

    Raises
    ------
    ArgumentError
        Naming the steps, robots and both sizes.
    """
    need = (steps + 1) * robots * SIMULATION_VALUES_PER_ROBOT * 8
    if need > MAX_SIMULATION_BYTES:
        raise ArgumentError(
            f"the simulation (--duration / --dt) must need <= {MAX_SIMULATION_BYTES / 2**30:.0f} "
            f"GiB, got {steps} steps x {robots} robots x {SIMULATION_VALUES_PER_ROBOT} values x "
            f"8 bytes = {need / 2**30:.1f} GiB")


_SIGMA_HELP = (
    "approach angle sigma of Proposition 1: 'paper' is the paper's, with |y_e| (only C^1 at "
    "y_e = 0, so the torque N jumps when y_e changes sign); 'smooth', not the paper's, "
    "replaces |y_e| by sqrt(y_e^2 + delta^2) - delta, which makes N continuous")


def add_scenario(parser: argparse.ArgumentParser) -> None:
    """``--scenario FILE``: the scenario TOML file (default: the built-in Section IV one)."""
    parser.add_argument("--scenario", metavar="FILE",
                        help="scenario TOML file (default: the built-in Section IV scenario)")


def add_out(parser: argparse.ArgumentParser, default: str | None = None) -> None:
    """``--out DIR``: the output directory, required unless it has a ``default``."""
    shown = "created" if default is None else f"default: {default}"
    parser.add_argument("--out", metavar="DIR", required=default is None, default=default,
                        help=f"output directory ({shown}; a non-empty one needs --force)")


def add_out_file(parser: argparse.ArgumentParser, metavar: str, what: str) -> None:
    """``--out FILE``: an output file (``what`` it holds), never written over without --force."""
    parser.add_argument("--out", metavar=metavar,
                        help=f"write {what} (an existing file needs --force)")


def add_force(parser: argparse.ArgumentParser, target: str = "a non-empty output directory"
              ) -> None:
    """``--force``: replace ``target`` (never replaced without it)."""
    parser.add_argument("--force", action="store_true", help=f"replace {target}")


def add_format(parser: argparse.ArgumentParser, choices: tuple[str, ...] = REPORT_FORMATS,
               what: str = "the report on stdout") -> None:
    """``--format``: the format of ``what`` (default: text)."""
    parser.add_argument("--format", choices=choices, default="text",
                        help=f"format of {what} (default: text)")


def add_law(parser: argparse.ArgumentParser, from_scenario: bool = True) -> None:
    """``--sigma {paper,smooth}`` and ``--delta D``: the law of Proposition 1.

    With ``from_scenario`` the defaults are the scenario's ``gains.sigma`` and
    ``gains.delta`` (see :func:`scenario_of`); without, ``paper`` and
    :data:`DEFAULT_DELTA` (see :func:`law_of`).
    """
    group = parser.add_argument_group("law of Proposition 1")
    if from_scenario:
        sigma_default = "the scenario's gains.sigma, 'paper' when it has none"
        delta_default = (f"the scenario's gains.delta if it uses the smooth sigma, else "
                         f"{DEFAULT_DELTA}")
    else:
        sigma_default, delta_default = "paper", str(DEFAULT_DELTA)
    group.add_argument("--sigma", choices=SIGMA_KINDS,
                       help=f"{_SIGMA_HELP} (default: {sigma_default})")
    group.add_argument("--delta", type=float, metavar="D",
                       help="width delta [m] of the smooth sigma, 0 < delta < eps0; only with "
                            f"the smooth sigma (default: {delta_default})")


def scenario_of(args: argparse.Namespace) -> Scenario:
    """The scenario of ``--scenario``, with the law of ``--sigma``/``--delta`` if given.

    Raises
    ------
    ScenarioError, GainsError
        For a bad file, or a ``--delta`` the law or the gains do not admit.
    """
    from cpfkit.simulation.scenario import load_scenario

    return load_scenario(args.scenario).with_law(args.sigma, args.delta)


def law_of(args: argparse.Namespace, gains: GainsLike) -> PathFollowingLaw:
    """The law of ``--sigma`` (default ``paper``) and ``--delta``, checked against ``gains``.

    Raises
    ------
    GainsError
        For a ``--delta`` without the smooth sigma, or outside ``(0, eps0)``.
    """
    from cpfkit.symbolic.control_law import path_following_law

    law = path_following_law(args.sigma or "paper", args.delta)
    law.check_gains(gains)
    return law
