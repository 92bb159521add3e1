"""The result of ``cpfkit run``: every stage's data, the verdict, and ``summary.json``.

:class:`RunResult` holds the outputs of the six stages (claims, eigen-analysis,
C package, simulation, figures, report) and decides the verdict: the design
holds when every claim holds, a globally reachable vertex exists, (17) holds,
the simulation settled and no speed reached v = 0. Each failed condition is
named, with its numbers, in :attr:`RunResult.failures`. :meth:`RunResult.summary`
is the machine-readable whole, built from the same functions as the JSON of
``cpfkit verify``, ``cpfkit eigen`` and ``cpfkit simulate``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

from cpfkit import __version__
from cpfkit.codegen.package import CPackage
from cpfkit.coordination.analysis import EigenReport
from cpfkit.limits import REACHABLE_LISTED_MAX
from cpfkit.reports.eigen import eigen_report_dict, sink_sets_text
from cpfkit.reports.trajectory import settling_text
from cpfkit.reports.verification import claim_dicts
from cpfkit.simulation.rates import RateComparison
from cpfkit.simulation.scenario import Scenario
from cpfkit.simulation.simulate import SimulationResult
from cpfkit.verification.registry import ClaimResult

__all__ = ["STAGES", "RunResult", "build_commands"]

#: The stages of ``cpfkit run``, in the order of the report.
STAGES = ("claims", "eigen", "codegen", "simulate", "figures", "report")
#: Subdirectory of the C package in the output directory.
PACKAGE_DIR = "c"


def build_commands(package_dir: str) -> tuple[str, ...]:
    """How to build and run the generated package in ``package_dir`` (from its parent)."""
    return (f"make -C {package_dir}", f"./{package_dir}/cpf_example trajectory_c.csv",
            f"cmake -S {package_dir} -B {package_dir}/build && cmake --build "
            f"{package_dir}/build")


def _g(x: float) -> str:
    return f"{x:.4g}"


@dataclass(frozen=True, repr=False)
class RunResult:
    """Everything ``cpfkit run`` computed (see :func:`cpfkit.reports.run.run`).

    Attributes
    ----------
    scenario : Scenario
    out : pathlib.Path
        The output directory.
    claims : tuple of ClaimResult
        The claims, checked with the scenario's gains and law.
    eigen : EigenReport
        The eigen-analysis of the scenario's graph, gains a, b and radii, with
        the exact certificate and the single-link failures.
    package : CPackage
        The generated C package (written to ``out/c``).
    simulation : SimulationResult or None
        None when the integration diverged (:attr:`simulation_error` says where).
    simulation_error : str or None
    files : Mapping[str, str]
        Every file written, by role (``"report.md"``, ``"fig4_paths"``, ...),
        as a path relative to :attr:`out`.
    captions : Mapping[str, str]
        The caption of each figure, by the figure's role.
    stage_seconds : Mapping[str, float]
        Wall time of each stage of :data:`STAGES`, and ``"total"``.
    claim_workers : int
        Worker processes that checked the claims beside the other stages; 0
        when they were checked in this process, after the others.
    rates : RateComparison or None
        The rates the linearisations predict (claims L1, C5) beside those fitted to
        the tails of the simulated errors; None without a simulation.
    """

    scenario: Scenario
    out: Path
    claims: tuple[ClaimResult, ...]
    eigen: EigenReport
    package: CPackage
    simulation: SimulationResult | None
    simulation_error: str | None
    files: Mapping[str, str]
    captions: Mapping[str, str]
    stage_seconds: Mapping[str, float]
    claim_workers: int = 0
    rates: RateComparison | None = None

    @cached_property
    def failures(self) -> tuple[str, ...]:
        """Every condition that does not hold, each named with its numbers; empty when all hold."""
        out = []
        failed = [c.id for c in self.claims if not c.passed]
        if failed:
            out.append(f"claims fail: {', '.join(failed)}")
        e = self.eigen
        c = e.condition17
        if not e.globally_reachable:
            out.append(f"no globally reachable vertex: the sink components {sink_sets_text(e)} "
                       "hear no one outside themselves and cannot agree on xi")
        if not e.condition17_holds:
            out.append(f"(17) fails: a^2/b = {_g(c.lhs)} is not above max Im(mu)^2/Re(mu) = "
                       f"{_g(c.rhs)} (margin {_g(c.lhs - c.rhs)}); b must be below b_max = "
                       f"{_g(c.b_max)} or a above a_min = {_g(c.a_min)}")
        if self.simulation is None:
            out.append(f"the simulation diverged: {self.simulation_error}")
        else:
            summary = self.simulation.summary()
            settling = summary["settling"]
            if not settling["converged"] and settling["time"] is not None:
                out.append(f"the simulation did not converge: {settling_text(summary)}")
            elif not settling["converged"]:
                labels, values = self.simulation.error_signals()
                worst = int(abs(values[-1]).argmax())
                out.append(f"the simulation did not settle: at t = {summary['duration']:g} s "
                           f"{labels[worst]} = {_g(values[-1, worst])} is not below "
                           f"{settling['tolerance']:g}")
            crossings = self.simulation.crossings
            if crossings:
                first = crossings[0]
                more = f" and {len(crossings) - 1} more" if len(crossings) > 1 else ""
                out.append(f"a speed reached v = 0 (outside Proposition 1): robot {first.robot} "
                           f"at t = {first.time:.4g} s{more}")
        return tuple(out)

    @property
    def ok(self) -> bool:
        """Every stage succeeded and every condition holds."""
        return not self.failures

    @property
    def exit_code(self) -> int:
        """0 when :attr:`ok`, 1 when a condition fails."""
        return 0 if self.ok else 1

    @property
    def verdict(self) -> str:
        """One line for a reviewer: the design holds, or which conditions fail."""
        if self.ok:
            sim = self.simulation.summary() if self.simulation is not None else {}
            c = self.eigen.condition17
            reachable = self.eigen.globally_reachable
            which = (f"vertex {reachable[0]} is" if len(reachable) == 1 else
                     f"vertices {', '.join(map(str, reachable))} are"
                     if len(reachable) <= REACHABLE_LISTED_MAX
                     else f"{len(reachable)} vertices are")
            return (f"the design holds: all {len(self.claims)} claims hold, {which} globally "
                    f"reachable, (17) holds ({_g(c.lhs)} > {_g(c.rhs)}), the fleet settled "
                    f"at t = {sim['settling']['time']:g} s and no speed reached v = 0")
        return "the design FAILS: " + "; ".join(self.failures)

    def summary(self) -> dict[str, Any]:
        """The machine-readable whole (``summary.json``).

        Keys: ``cpfkit`` (version), ``scenario``, ``verdict`` (``ok``,
        ``text``, ``failures``), ``claims`` (the objects of ``cpfkit verify
        --format json``), ``eigen`` (the object of ``cpfkit eigen --format
        json``), ``simulation`` (the ``summary.json`` of ``cpfkit simulate``,
        or None), ``simulation_error``, ``codegen`` (``directory``, ``files``
        with their sizes, ``precision``, ``generator``, ``input_sha256``,
        ``build``), ``files``, ``stage_seconds``, ``claim_workers`` and ``rates`` (the
        predicted and fitted rate of each error, or None).
        """
        return {
            "cpfkit": __version__,
            "scenario": self.scenario.name,
            "verdict": {"ok": self.ok, "text": self.verdict, "failures": list(self.failures)},
            "claims": claim_dicts(self.claims, self.scenario.law),
            "eigen": eigen_report_dict(self.eigen),
            "simulation": None if self.simulation is None else self.simulation.summary(),
            "simulation_error": self.simulation_error,
            "codegen": {"directory": PACKAGE_DIR,
                        "files": self.package.file_sizes,
                        "precision": self.package.precision,
                        "generator": self.package.generator,
                        "input_sha256": self.package.input_hash,
                        "build": list(build_commands(PACKAGE_DIR))},
            "files": dict(self.files),
            "stage_seconds": dict(self.stage_seconds),
            "claim_workers": self.claim_workers,
            "rates": None if self.rates is None else [r.as_dict() for r in self.rates.rows],
        }

    def __repr__(self) -> str:
        return (f"<RunResult {self.scenario.name!r} -> {str(self.out)!r}: "
                f"{'holds' if self.ok else 'FAILS (' + str(len(self.failures)) + ')'}; "
                f"{sum(c.passed for c in self.claims)} of {len(self.claims)} claims, "
                f"{'coordinated' if self.eigen.coordinated else 'not coordinated'}, "
                f"{self.stage_seconds.get('total', 0.0):.1f} s>")
