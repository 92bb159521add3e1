"""Path families: how the ``path`` input of a robot's Functions becomes its frame and errors.

Every robot Function (:mod:`cpfkit.symbolic.robot`) has a ``path`` input of
five numbers whose meaning is fixed by the family of the fleet's paths:

``ArcFamily`` (lines and circles, :data:`ARC_PATH_NAMES`)
    ``x0, y0, h0, kappa, R``: start point, start heading, constant curvature
    and ``R = ds/dxi``. Nothing of the geometry is baked into the code, so one
    library serves every line and circle. The frame sits at abscissa s
    (``tau = s``, ``|q'| = 1``).

``CurveFamily`` (general curves, :data:`CURVE_PATH_NAMES`)
    ``curve, ox, oy, scale, R``: robot i follows ``o + scale q_k(tau)``, a copy of
    template ``k = curve`` (0-based) of the family, whose jets are baked into
    the code (spline knots and coefficients as constant data). The frame sits
    at the curve parameter tau; ``c_c`` and ``dc_c/ds`` come from the jet
    (:func:`~cpfkit.symbolic.curve.curve_geometry`), and tau moves at
    ``s_dot / |q'(tau)|``.

Both return the same terms (:meth:`ArcFamily.controller`), so the closed loop
of :mod:`cpfkit.symbolic.robot` is written once.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import casadi as ca

from cpfkit.errors import ScenarioError
from cpfkit.symbolic.backend import CASADI
from cpfkit.symbolic.control_law import PathFollowingLaw
from cpfkit.symbolic.curve import Curve, CurvePath, ExpressionCurve, geometry_function
from cpfkit.symbolic.frenet import frame_errors, wrap_angle
from cpfkit.symbolic.functions import GAIN_NAMES, controller_function, curve_law_function
from cpfkit.symbolic.path import Circle, Line, arc_position, arc_tangent_angle

__all__ = ["ARC", "ARC_PATH_NAMES", "CURVE_PATH_NAMES", "ArcFamily", "CurveFamily",
           "FormationCoverage", "PathFamily", "formation_coverage", "path_family"]

ARC_PATH_NAMES = ("x0", "y0", "h0", "kappa", "R")
CURVE_PATH_NAMES = ("curve", "ox", "oy", "scale", "R")
#: Controller terms that a family gives the closed loop.
_TERMS = ("N", "s_dot", "x_e", "y_e", "psi_e", "sigma", "phi", "psi_T", "speed")


@dataclass(frozen=True)
class ArcFamily:
    """Lines and circles, with their geometry as run-time data (:data:`ARC_PATH_NAMES`)."""

    kind = "arc"
    names = ARC_PATH_NAMES

    def vector(self, path: Line | Circle) -> tuple[float, ...]:
        """The ``path`` input ``(x0, y0, h0, kappa, R)`` of a line or circle."""
        return (*path.arc(), path.radius)

    def controller(self, law: PathFollowingLaw, st: dict[str, Any], pa: dict[str, Any],
                   F: Any, ga: dict[str, Any]) -> dict[str, Any]:
        """Proposition 1 at the frame at abscissa s: the terms :data:`_TERMS`."""
        pf = controller_function(law)(
            x=st["x"], y=st["y"], psi=st["psi"], v=st["v"], r=st["r"], s=st["s"],
            x0=pa["x0"], y0=pa["y0"], h0=pa["h0"], kappa=pa["kappa"], F=F,
            **{g: ga[g] for g in GAIN_NAMES})
        return {**pf, "psi_T": arc_tangent_angle(st["s"], pa["h0"], pa["kappa"]), "speed": 1}

    def describe(self) -> dict[str, Any]:
        """Plain data for hashes."""
        return {"kind": self.kind}


ARC = ArcFamily()


@dataclass(frozen=True)
class CurveFamily:
    """Copies of template curves, whose jets are baked into the code (:data:`CURVE_PATH_NAMES`).

    Parameters
    ----------
    templates : tuple of Curve
        Template k is selected by ``curve = k`` in a robot's path input.
    """

    templates: tuple[Curve, ...]
    kind = "curve"
    names = CURVE_PATH_NAMES

    def __post_init__(self) -> None:
        templates = tuple(self.templates)
        if not templates or not all(isinstance(t, Curve) for t in templates):
            raise ScenarioError(f"a curve family needs at least one Curve, got {templates!r}")
        object.__setattr__(self, "templates", templates)

    def vector(self, path: CurvePath) -> tuple[float, ...]:
        """The ``path`` input ``(curve, ox, oy, scale, R)`` of a copy of one template."""
        index = next(k for k, t in enumerate(self.templates) if t is path.curve)
        return (float(index), *path.offset, path.scale, path.radius)

    def jet(self, index: Any, tau: Any) -> Any:
        """The template jet at tau, as a CasADi call (one branch evaluated in C)."""
        return _jet_call(self)(index, tau)

    def controller(self, law: PathFollowingLaw, st: dict[str, Any], pa: dict[str, Any],
                   F: Any, ga: dict[str, Any]) -> dict[str, Any]:
        """Proposition 1 at the frame at parameter tau: the terms :data:`_TERMS`."""
        jet = ca.vertsplit(self.jet(pa["curve"], st["tau"]))
        c = pa["scale"]
        px, py = pa["ox"] + c * jet[0], pa["oy"] + c * jet[1]
        psi_T, c_c, dc_ds, speed = geometry_function()(ca.vertcat(*(c * d for d in jet)))
        x_e, y_e = frame_errors(st["x"], st["y"], px, py, psi_T, CASADI)
        psi_e = wrap_angle(st["psi"] - psi_T, CASADI)
        out = curve_law_function(law)(
            x_e=x_e, y_e=y_e, psi_e=psi_e, v=st["v"], r=st["r"], s=st["s"], F=F, c_c=c_c,
            dc_ds=dc_ds, **{g: ga[g] for g in GAIN_NAMES})
        return {"N": out["N"], "s_dot": out["s_dot"], "x_e": x_e, "y_e": y_e, "psi_e": psi_e,
                "sigma": out["sigma"], "phi": out["phi"], "psi_T": psi_T, "speed": speed}

    def describe(self) -> dict[str, Any]:
        """Plain data for hashes: the kind and every template."""
        return {"kind": self.kind, "templates": [t.describe() for t in self.templates]}


PathFamily = ArcFamily | CurveFamily


@lru_cache(maxsize=32)
def _jet_call(family: CurveFamily) -> ca.Function:
    """``(curve index, tau) -> jet``: a Switch over the templates, never inlined into SX."""
    index, tau = ca.MX.sym("curve"), ca.MX.sym("tau")
    jets = [t.jet_function for t in family.templates]
    if len(jets) == 1:
        out = jets[0](tau)
    else:
        switch = ca.Function.conditional("cpf_curve_switch", jets, jets[0])
        out = switch(index, tau)
    return ca.Function("cpf_curve", [index, tau], [out], ["curve", "tau"], ["jet"],
                       {"never_inline": True})


@lru_cache(maxsize=256)
def _arc_curve(path: Line | Circle) -> Curve:
    """A line or circle as a curve of the curve family (when it shares a fleet with curves).

    Cached by the (frozen) path, so that a fleet's family, and the code built from it,
    is the same object each time it is asked for.
    """
    x0, y0, h0, kappa = path.arc()
    if isinstance(path, Circle):
        span, closed = 2 * math.pi * path.radius, True
    else:
        span, closed = 1.0, False
    return ExpressionCurve(lambda t: arc_position(t, x0, y0, h0, kappa, CASADI), (0.0, span),
                           closed)


def path_family(paths: Sequence[Any]) -> tuple[PathFamily, list[tuple[float, ...]]]:
    """The family of a fleet's paths and each robot's ``path`` input.

    Lines and circles alone give :data:`ARC`; any :class:`CurvePath` puts the
    fleet in a :class:`CurveFamily` whose templates are the distinct curves in
    order of first use (a line or circle among them becomes a curve too).
    """
    if all(isinstance(p, Line | Circle) for p in paths):
        return ARC, [ARC.vector(p) for p in paths]
    copies = [p if isinstance(p, CurvePath) else CurvePath(_arc_curve(p), template="")
              for p in paths]
    templates: list[Curve] = []
    for p in copies:
        if not any(t is p.curve for t in templates):
            templates.append(p.curve)
    family = CurveFamily(tuple(templates))
    return family, [family.vector(p) for p in copies]


@dataclass(frozen=True)
class FormationCoverage:
    """Whether Proposition 2's constant C = diag(1/R_i) describes the fleet's formation."""

    covered: bool
    reason: str


def formation_coverage(paths: Sequence[Any]) -> FormationCoverage:
    """Say whether the paths are copies of one path that keep C = diag(1/R_i) constant.

    Lines and circles have constant R_i. Curves are covered when every robot
    follows a translated or scaled copy of one template (R_i = scale_i); curves
    that are not copies of one template (drawn independently, or offset curves)
    would need an R_i(xi) that is not constant for equal xi to mean a formation.
    """
    curves = [p for p in paths if isinstance(p, CurvePath)]
    if not curves:
        return FormationCoverage(True, "lines and circles: R_i = ds_i/dxi_i is constant, "
                                       "so C = diag(1/R_i) is constant (Proposition 2)")
    if len(curves) == len(paths) and all(p.curve is curves[0].curve for p in curves):
        name = curves[0].template or "the template"
        return FormationCoverage(True, f"every path is a translated or scaled copy of {name}: "
                                       "R_i = scale_i is constant, so C = diag(1/R_i) is "
                                       "constant and Proposition 2 applies")
    return FormationCoverage(False, "the paths are not translated or scaled copies of one "
                                    "template: a formation over them needs an R_i(xi) that is "
                                    "not constant, which Proposition 2 does not cover (the "
                                    "robots still synchronise xi_i = s_i/R_i with the constant "
                                    "R_i used here)")
