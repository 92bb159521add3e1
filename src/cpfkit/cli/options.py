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

if TYPE_CHECKING:
    from cpfkit.simulation.scenario import Scenario
    from cpfkit.symbolic.control_law import GainsLike, PathFollowingLaw

__all__ = ["DEFAULT_DELTA", "REPORT_FORMATS", "SIGMA_KINDS", "add_force", "add_format",
           "add_law", "add_out", "add_scenario", "law_of", "scenario_of"]

#: ``--sigma`` choices (:data:`cpfkit.symbolic.control_law.SIGMA_KINDS`).
SIGMA_KINDS = ("paper", "smooth")
#: Default ``--delta`` of the smooth sigma (:data:`cpfkit.symbolic.control_law.DEFAULT_DELTA`).
DEFAULT_DELTA = 0.05
#: ``--format`` choices of the reports that have text and JSON forms.
REPORT_FORMATS = ("text", "json")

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
