"""The command line: a light parser whose choices are the library's."""

from __future__ import annotations

import subprocess
import sys

from cpfkit.cli import codegen as cli_codegen
from cpfkit.cli import options as cli_options
from cpfkit.cli import run as cli_run
from cpfkit.cli import simulate as cli_simulate
from cpfkit.cli.main import main


def test_cli_choices_are_those_of_the_library():
    from cpfkit.codegen.package import PRECISIONS
    from cpfkit.reports.run import DEFAULT_OUT
    from cpfkit.reports.run_report import FIGURE_FORMATS
    from cpfkit.simulation.simulate import BACKENDS
    from cpfkit.symbolic.control_law import DEFAULT_DELTA, SIGMA_KINDS

    assert cli_codegen.PRECISIONS == PRECISIONS
    assert (cli_options.SIGMA_KINDS, cli_options.DEFAULT_DELTA) == (SIGMA_KINDS, DEFAULT_DELTA)
    assert cli_simulate.BACKENDS == BACKENDS
    assert (cli_run.DEFAULT_OUT, cli_run.FIGURE_FORMATS) == (DEFAULT_OUT, FIGURE_FORMATS)
    from cpfkit.cli import montecarlo as cli_montecarlo
    from cpfkit.limits import MAX_RUNS

    assert cli_montecarlo.MAX_RUNS == MAX_RUNS


def test_building_the_parser_loads_no_heavy_library():
    code = "from cpfkit.cli.main import build_parser; build_parser()"
    out = subprocess.run([sys.executable, "-X", "importtime", "-c", code], capture_output=True,
                         text=True, check=True)
    modules = {line.split("|")[-1].strip().split(".")[0] for line in out.stderr.splitlines()
               if line.startswith("import time:")}
    assert not modules & {"casadi", "sympy", "matplotlib", "scipy"}


def test_every_subcommand_is_registered(capsys):
    assert main(["--help"]) == 0
    text = capsys.readouterr().out
    for name in ("run", "verify", "eigen", "codegen", "simulate"):
        assert f"    {name}" in text
    assert main([]) == 2
