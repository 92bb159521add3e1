"""cpfkit: coordinated path following of wheeled robots, verified symbolically.

The package implements the controller of Ghabcheloo, Pascoal, Silvestre and
Kaminer (path following, Proposition 1; coordination over a directed
communication graph, Proposition 2), proves its stability claims with sympy,
evaluates it with CasADi and exports it as C.

One import reaches the main objects; they are loaded on first use, so
``import cpfkit`` loads neither CasADi, sympy nor matplotlib::

    import cpfkit as cpf

    scenario = cpf.Scenario(
        robots=[cpf.Robot(cpf.Circle(radius=r, start_angle=-1.5707963267948966),
                          x=0.0, y=-5.0, psi=0.0, v=0.2) for r in (2.0, 3.0, 4.0)],
        graph=[[1, 2], [2, 3], [3, 1]])
    result = cpf.simulate(scenario)
    result.plot()
    cpf.eigen_report(scenario.graph, scenario.coordination).plot()
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

#: Public name -> module that defines it.
_EXPORTS = {
    "Circle": "cpfkit.symbolic.path",
    "CompositeCurve": "cpfkit.symbolic.composite",
    "CurvePath": "cpfkit.symbolic.curve",
    "ExpressionCurve": "cpfkit.symbolic.curve",
    "Piece": "cpfkit.symbolic.composite",
    "SplineCurve": "cpfkit.symbolic.spline",
    "ClaimError": "cpfkit.verification.registry",
    "CodegenError": "cpfkit.errors",
    "CoordinationGains": "cpfkit.coordination.gains",
    "CpfkitError": "cpfkit.errors",
    "Digraph": "cpfkit.graph.digraph",
    "DivergenceError": "cpfkit.simulation.backends",
    "EigenReport": "cpfkit.coordination.analysis",
    "Gains": "cpfkit.symbolic.gains",
    "GainsError": "cpfkit.errors",
    "GraphError": "cpfkit.errors",
    "Line": "cpfkit.symbolic.path",
    "OutputError": "cpfkit.reports.output",
    "OutputExistsError": "cpfkit.reports.output",
    "Robot": "cpfkit.simulation.scenario",
    "RunError": "cpfkit.reports.run",
    "RunResult": "cpfkit.reports.run_result",
    "Scenario": "cpfkit.simulation.scenario",
    "ScenarioError": "cpfkit.errors",
    "SimulationResult": "cpfkit.simulation.simulate",
    "default_scenario": "cpfkit.simulation.scenario",
    "eigen_report": "cpfkit.coordination.analysis",
    "generate_package": "cpfkit.codegen.package",
    "load_scenario": "cpfkit.simulation.scenario",
    "run": "cpfkit.reports.run",
    "run_claims": "cpfkit.verification.registry",
    "simulate": "cpfkit.simulation.simulate",
    "waypoint_curve": "cpfkit.symbolic.spline",
}

__all__ = [*sorted(_EXPORTS), "__version__"]


def __getattr__(name: str) -> Any:
    if name == "__version__":
        from importlib.metadata import PackageNotFoundError, version

        try:
            value = version("cpfkit")
        except PackageNotFoundError:  # pragma: no cover - running from a source tree
            value = "0.0.0+unknown"
    elif name in _EXPORTS:
        value = getattr(import_module(_EXPORTS[name]), name)
    else:
        raise AttributeError(f"module 'cpfkit' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return list(__all__)
