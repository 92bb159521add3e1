"""The report of ``cpfkit run``: its figures, and ``report.md`` and ``report.html`` from one model.

:func:`run_figures` composes the figure files from the figure functions of
:mod:`cpfkit.reports.figures` and :mod:`cpfkit.reports.eigen_plot`;
:func:`write_figures` saves them; :func:`report_blocks` lays out the report
of a :class:`~cpfkit.reports.run_result.RunResult` (verdict first, then the
scenario, the claims, the coordination analysis, the simulation, the
generated C and the stage times), which :mod:`cpfkit.reports.document`
renders as Markdown and as self-contained HTML. Every number is read from the
results, through the same row functions as ``cpfkit eigen`` and the same
summary as ``cpfkit simulate``.
"""

from __future__ import annotations

import io
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from matplotlib.figure import Figure

from cpfkit.coordination.analysis import EigenReport
from cpfkit.limits import CROSSINGS_TABLE_ROWS
from cpfkit.reports.document import (
    IMAGE_TYPES,
    Block,
    Code,
    Heading,
    Image,
    Items,
    Paragraph,
    Table,
)
from cpfkit.reports.eigen import (
    EIGENVALUE_HEADER,
    LINK_FAILURE_HEADER,
    eigen_verdict,
    eigenvalue_rows,
    exact_rows,
    link_failure_rows,
    sink_sets_text,
    summary_rows,
)
from cpfkit.reports.eigen_plot import plot_eigen_report
from cpfkit.reports.figures import (
    LOG_FLOOR,
    LYAPUNOV_FLOOR,
    plot_controls,
    plot_coordination_errors,
    plot_lyapunov,
    plot_path_errors,
    plot_paths,
    plot_speeds,
    xi_unit,
)
from cpfkit.reports.rate_figure import plot_rates
from cpfkit.reports.rate_table import rate_table
from cpfkit.reports.run_result import PACKAGE_DIR, STAGES, RunResult, build_commands
from cpfkit.reports.trajectory import settling_text
from cpfkit.simulation.metrics import SETTLING_TOLERANCE
from cpfkit.simulation.rates import RateComparison
from cpfkit.simulation.simulate import SimulationResult
from cpfkit.symbolic.control_law import law_label
from cpfkit.symbolic.curve import CurvePath
from cpfkit.symbolic.path import Circle
from cpfkit.symbolic.robot import ROBOT_GAIN_NAMES

__all__ = ["FIGURE_DIR", "FIGURE_FORMATS", "ReportFigure", "WrittenFigures", "report_blocks",
           "run_figures", "write_figures"]

#: Formats of ``--figure-format``.
FIGURE_FORMATS = ("png", "svg", "pdf")
#: Subdirectory of the figures in the output directory.
FIGURE_DIR = "figures"
#: Resolution of PNG figures [dots per inch].
PNG_DPI = 130


@dataclass(frozen=True)
class ReportFigure:
    """One figure file of the report: its name (file stem), the figure and its caption."""

    name: str
    figure: Figure
    caption: str


def _stacked(size: tuple[float, float] = (7.2, 7.0)) -> tuple[Figure, list]:
    figure = Figure(figsize=size, layout="constrained")
    return figure, list(figure.subplots(2, 1, sharex=True))


def run_figures(simulation: SimulationResult | None, eigen: EigenReport,
                tolerance: float = SETTLING_TOLERANCE,
                rates: RateComparison | None = None) -> list[ReportFigure]:
    """The figures of the report, in report order (none of the simulation's if it is None;
    the rates figure with ``rates``)."""
    out: list[ReportFigure] = []
    if simulation is not None:
        unit = xi_unit(simulation)
        out.append(ReportFigure("fig4_paths", plot_paths(simulation).figure,
                                "Fig. 4 (left): the paths (grey), the trajectories from their "
                                "start points (circles) and the final poses (arrowheads along "
                                "the heading), equal axes [m]."))
        out.append(ReportFigure("fig4_speeds", plot_speeds(simulation).figure,
                                "Fig. 4 (right): the speeds v_i [m/s]; dashed, the targets "
                                "R_i v_L that coordination demands (eq. 8)."))
        figure, (top, bottom) = _stacked()
        plot_coordination_errors(simulation, top)
        plot_coordination_errors(simulation, bottom, edges=True, log=True, tolerance=tolerance)
        top.set_xlabel("")
        bottom.set_title("")
        out.append(ReportFigure("fig5_coordination", figure,
                                f"Fig. 5 (left): above, the coordination errors xi_1 - xi_j "
                                f"[{unit}] as in the paper; below, |xi_i - xi_j| over every "
                                f"edge [i, j] on a log scale (below {LOG_FLOOR:g}, float64 "
                                f"rounding, drawn at {LOG_FLOOR:g}), with the settling tolerance "
                                f"{tolerance:g}; one colour per pair of robots."))
        figure, (top, bottom) = _stacked()
        plot_path_errors(simulation, top)
        plot_path_errors(simulation, bottom, log=True, tolerance=tolerance)
        top.set_xlabel("")
        bottom.set_title("")
        out.append(ReportFigure("fig5_path_errors", figure,
                                "Fig. 5 (right): above, the path-following errors y_e,i [m]; "
                                f"below, |y_e,i| on a log scale (drawn at {LOG_FLOOR:g} below it) "
                                f"with the tolerance {tolerance:g} m."))
        out.append(ReportFigure("lyapunov", plot_lyapunov(simulation).figure,
                                "V_i of (5) (solid) and V2_i = V_i + (r_i - phi_i)^2/2 (dashed), "
                                f"log scale (values below {LYAPUNOV_FLOOR:g} drawn at it): (6) "
                                "makes V2 non-increasing while sign(v) is constant; dotted "
                                "lines mark crossings of v = 0, where sigma jumps."))
        figure, (top, bottom) = _stacked()
        plot_controls(simulation, top, control="F")
        plot_controls(simulation, bottom, control="N")
        top.set_xlabel("")
        out.append(ReportFigure("controls", figure,
                                "The actuator effort the design asks for: force F_i [N] and "
                                "torque N_i [N m] (m = I = 1)."))
        if rates is not None:
            out.append(ReportFigure("rates", plot_rates(simulation, rates),
                                    "Convergence rates: each error on a log scale, measured "
                                    "from where the run settles; over its tail, drawn 30 "
                                    "times above it, the fitted exponential (black, dashed) "
                                    "and the slope of the predicted rate from the same start "
                                    "(dotted). Their rates [1/s] are in the legend and in the "
                                    "table above."))
    out.append(ReportFigure("eigenvalues", plot_eigen_report(eigen).figure,
                            "Left: the Laplacian spectrum sigma(L) (circles) and the "
                            "closed-loop eigenvalues of A_cl (20) (crosses). Right: the "
                            "spectral abscissa of A_cl against b for the design's a; it "
                            "crosses 0 at b_max (dashed) when some mu is complex."))
    return out


@dataclass(frozen=True)
class WrittenFigures:
    """Where :func:`write_figures` put each figure, and the images the HTML embeds."""

    files: Mapping[str, str]
    images: Mapping[str, tuple[str, bytes]]


def write_figures(figures: list[ReportFigure], root: Path, fmt: str = "png") -> WrittenFigures:
    """Save ``figures`` under ``root/figures`` as ``fmt``.

    Returns
    -------
    WrittenFigures
        ``files``: figure name -> path relative to ``root``. ``images``: that
        path -> (MIME type, bytes) to embed in HTML: the file itself for PNG
        and SVG, a PNG rendering for PDF.
    """
    if fmt not in FIGURE_FORMATS:
        raise ValueError(f"figure format must be one of {', '.join(FIGURE_FORMATS)}, "
                         f"got {fmt!r}")
    (root / FIGURE_DIR).mkdir(exist_ok=True)
    files: dict[str, str] = {}
    images: dict[str, tuple[str, bytes]] = {}
    for fig in figures:
        rel = f"{FIGURE_DIR}/{fig.name}.{fmt}"
        options = {"dpi": PNG_DPI} if fmt == "png" else {}
        # Fixed metadata: the same run gives the same files (no creation date).
        metadata = {"Software": "cpfkit"} if fmt == "png" else (
            {"Creator": "cpfkit", "CreationDate": None} if fmt == "pdf" else {"Date": None})
        fig.figure.savefig(root / rel, format=fmt, metadata=metadata, **options)
        files[fig.name] = rel
        if fmt in ("png", "svg"):
            images[rel] = (IMAGE_TYPES[f".{fmt}"], (root / rel).read_bytes())
        else:
            buffer = io.BytesIO()
            fig.figure.savefig(buffer, format="png", dpi=PNG_DPI, metadata={"Software": "cpfkit"})
            images[rel] = ("image/png", buffer.getvalue())
    return WrittenFigures(files, images)


# ------------------------------------------------------------------------------ numbers
def _e(x: float) -> str:
    return f"{x:.3e}"


def _g(x: float) -> str:
    return "inf" if math.isinf(x) else f"{x:.4g}"


def _path_text(path: object) -> str:
    if isinstance(path, CurvePath):
        return curve_text(path)
    if isinstance(path, Circle):
        return (f"circle, centre ({_g(path.center[0])}, {_g(path.center[1])}) m, radius "
                f"{_g(path.radius)} m, {path.direction}, start angle {_g(path.start_angle)} rad")
    x0, y0, h0, _ = path.arc()  # type: ignore[attr-defined]
    return f"line through ({_g(x0)}, {_g(y0)}) m, heading {_g(h0)} rad"


def curve_text(path: CurvePath) -> str:
    """A robot's curve in words: its template and kind, length and segments, and the copy."""
    curve = path.curve
    kind = f"{curve.kind}{', closed' if curve.closed else ', open'}"
    pieces = getattr(curve, "segments", None)
    extent = f"{_g(curve.length)} m" + (f", {pieces} segments" if pieces else "")
    name = f"copy of {path.template!r}" if path.template else "curve"
    dx, dy = path.translate
    copy = f"translated by ({_g(dx)}, {_g(dy)}) m"
    if path.scale != 1:
        copy += f", scaled by {_g(path.scale)} about ({_g(path.center[0])}, {_g(path.center[1])})"
    return f"{name} ({kind}, {extent}), {copy}"


def curve_notes(sc: Any) -> list[Block]:
    """What the curves mean: the tau convention, Proposition 2's coverage, joints of N."""
    if not any(isinstance(r.path, CurvePath) for r in sc.robots):
        return []
    f = sc.formation
    text = ("The paths are curves q(tau): the virtual target moves on the curve's own "
            "parameter, tau_dot = s_dot / |q'(tau)|, and its arc length s is integrated beside "
            "it; c_c(tau) and dc_c/ds come from the curve's jet by CasADi AD. ")
    text += ("Proposition 2: " if f.covered else "Proposition 2 does NOT cover this formation: ")
    blocks: list[Block] = [Paragraph(text + f.reason + ".", strong=not f.covered)]
    curves = {id(r.path.curve): r.path for r in sc.robots if isinstance(r.path, CurvePath)}
    for path in curves.values():
        joints = path.curve.joints()
        name = repr(path.template) if path.template else "a robot's curve"
        if joints:
            where = "; ".join(f"s = {_g(path.curve.arc_length(tau))} m ({what})"
                              for tau, what in joints)
            blocks.append(Paragraph(f"The torque N jumps at the joints of {name} where c_c or "
                                    f"dc_c/ds jumps (s on the template): {where}.",
                                    strong=True))
        else:
            blocks.append(Paragraph(f"{name} is C^3 throughout: c_c, dc_c/ds and the torque N "
                                    "are continuous along it."))
    return blocks


# ------------------------------------------------------------------------------ sections
def _scenario_blocks(result: RunResult) -> list[Block]:
    sc = result.scenario
    g, c = sc.gains, sc.coordination
    robots = tuple((str(i + 1), _path_text(r.path), _g(r.path.radius),
                    f"({_g(r.x)}, {_g(r.y)}) m, psi {_g(r.psi)} rad, v {_g(r.v)} m/s")
                   for i, r in enumerate(sc.robots))
    edges = ", ".join(f"[{i}, {j}]" for i, j in sc.graph.edge_list()) or "none"
    return [
        Heading("Scenario"),
        Paragraph(f"{sc.name}: {sc.n} robots; leader speed v_L = {_g(sc.leader_speed)} "
                  f"(rate of xi: rad/s on circles, m/s on lines); RK4 with dt = {_g(sc.dt)} s "
                  f"over {_g(sc.duration)} s."),
        Table(("robot", "path", "R_i = ds/dxi", "start"), robots),
        *curve_notes(sc),
        Table(ROBOT_GAIN_NAMES,
              ((_g(g.k1), _g(g.k2), _g(g.k3), _g(g.k4), _g(g.eps0), _g(c.a), _g(c.b)),)),
        Paragraph(f"Law of Proposition 1: {law_label(sc.law)}; the claims, the C package "
                  "and the simulation all use it."),
        Paragraph(f"Communication graph, edges [i, j] (robot i receives xi_j from robot j): "
                  f"{edges}. L = D - A with D the out-degree, so every row of L sums to 0."),
    ]


def _claim_blocks(result: RunResult) -> list[Block]:
    held = sum(c.passed for c in result.claims)
    rows = tuple((c.id, c.equation, c.method, "yes" if c.passed else "NO", f"{c.seconds:.2f}",
                  c.detail) for c in result.claims)
    return [
        Heading("Claims (cpfkit verify)"),
        Paragraph(f"{held} of {len(result.claims)} claims hold. Exact claims are proven by "
                  "sympy with symbolic gains; sampled claims evaluate CasADi at random states "
                  "with the scenario's gains k1..k4, eps0, for the law "
                  f"{law_label(result.scenario.law)}."),
        Table(("id", "equation", "method", "holds", "seconds", "detail"), rows),
    ]


def _eigen_blocks(result: RunResult) -> list[Block]:
    e = result.eigen
    rows, hidden = eigenvalue_rows(e)
    blocks: list[Block] = [
        Heading("Coordination (Proposition 2, cpfkit eigen)"),
        Paragraph(eigen_verdict(e, exit_code=False), strong=True),
        Table(("quantity", "value"), tuple(summary_rows(e))),
        Heading("Eigenvalues", 3),
        Paragraph("mu in sigma(L); lambda_1,2 are the roots of lambda^2 + a lambda + b mu, the "
                  "eigenvalues of A_cl (20) besides -a."),
        Table(EIGENVALUE_HEADER, tuple(rows)),
    ]
    if hidden:
        blocks.append(Paragraph(f"{hidden} more rows in summary.json."))
    if e.exact is not None:
        blocks += [Heading("Exact certificate", 3), Paragraph(e.exact.method),
                   Table(("item", "value"), tuple(exact_rows(e)))]
    if e.link_failures is not None:
        blocks.append(Heading("What a lost link does", 3))
        if e.link_failures.skipped:
            blocks.append(Paragraph(e.link_failures.skipped))
        else:
            critical = ", ".join(f"[{i}, {j}]" for i, j in e.link_failures.critical) or "none"
            blocks += [Paragraph(f"Each edge removed in turn, with the same gains. Critical "
                                 f"links (their loss ends coordination): {critical}."),
                       Table(LINK_FAILURE_HEADER, tuple(link_failure_rows(e)))]
    blocks.append(Image(result.files["eigenvalues"], _caption(result, "eigenvalues")))
    return blocks


def _caption(result: RunResult, name: str) -> str:
    return result.captions.get(name, name)


def _simulation_blocks(result: RunResult) -> list[Block]:
    blocks: list[Block] = [Heading("Simulation (cpfkit simulate)")]
    sim = result.simulation
    if sim is None:
        return [*blocks, Paragraph(f"The integration diverged: {result.simulation_error}",
                                   strong=True)]
    s = sim.summary()
    err = s["final_errors"]
    blocks.append(Paragraph(
        f"Generated C (backend {s['backend']}), {s['steps']} RK4 steps of {s['dt']:g} s "
        f"({s['wall_time_s']:.3f} s wall time, including any build of the C library)."))
    settled = settling_text(s)
    blocks.append(Paragraph(settled[0].upper() + settled[1:]
                            + " (errors: x_e, y_e, psi_e, eta_i and xi_i - xi_j over the edges).",
                            strong=True))
    rows = tuple((str(i + 1), _e(err["x_e"][i]), _e(err["y_e"][i]), _e(err["psi_e"][i]),
                  _e(err["eta"][i]), _g(s["final_speeds"][i]), _g(s["speed_targets"][i]))
                 for i in range(sim.n))
    blocks += [Heading("Final errors", 3),
               Table(("robot", "x_e [m]", "y_e [m]", "psi_e [rad]", "eta = v - R v_L [m/s]",
                      "v [m/s]", "R v_L [m/s]"), rows)]
    coordination = tuple((k, _e(x)) for k, x in err["coordination"].items())
    if coordination:
        blocks.append(Table(("edge error", f"final value [{xi_unit(sim)}]"), coordination))
    spread = (f"Spread of xi over the whole fleet at the end (max xi - min xi): "
              f"{_e(err['xi_spread'])} {xi_unit(sim)}.")
    if not result.eigen.globally_reachable:
        spread += (" The errors over the edges do not see it: the sink components "
                   f"{sink_sets_text(result.eigen)} hear no one outside themselves, so each "
                   "agrees within itself and they settle apart.")
    blocks.append(Paragraph(spread, strong=not result.eigen.globally_reachable))
    crossings = s["speed_crossings"]
    blocks.append(Heading("Crossings of v = 0", 3))
    blocks.append(Paragraph("none: every speed kept its sign, as Proposition 1 assumes" if not
                            crossings else f"{len(crossings)} crossing"
                            f"{'s' if len(crossings) > 1 else ''} (sign(v) changes, so sigma "
                            "jumps: outside Proposition 1)"))
    if crossings:
        blocks.append(Table(("robot", "t [s]", "direction"),
                            tuple((str(c["robot"]), f"{c['time']:.4f}", c["direction"])
                                  for c in crossings[:CROSSINGS_TABLE_ROWS])))
    peaks = s["peaks"]
    blocks += [Heading("Actuator effort", 3),
               Table(("robot", "peak |F| [N]", "at t [s]", "peak |N| [N m]", "at t [s]"),
                     tuple((str(i + 1), _g(peaks["F"][i]["value"]), _g(peaks["F"][i]["time"]),
                            _g(peaks["N"][i]["value"]), _g(peaks["N"][i]["time"]))
                           for i in range(sim.n)))]
    blocks += _rate_blocks(result)
    for name in ("fig4_paths", "fig4_speeds", "fig5_coordination", "fig5_path_errors",
                 "lyapunov", "controls"):
        blocks.append(Image(result.files[name], _caption(result, name)))
    return blocks


def _rate_blocks(result: RunResult) -> list[Block]:
    if result.rates is None:
        return []
    header, rows, notes = rate_table(result.rates)
    blocks: list[Block] = [
        Heading("Convergence rates: predicted and measured", 3),
        Paragraph("Predicted: the local rate of each robot's path-following loop, linearised "
                  "at the path at its speed R_i v_L (claim L1), and for the coordination "
                  "errors the slower of A_cl's rate (claims C2, C5) and the path-following "
                  "rates, which drive them through s_dot (4). Measured: the slope of the tail "
                  "of each error, from 1e-3 of its peak to its floor (last half, in decades). "
                  "cpfkit design chooses the gains for these rates."),
        Table(tuple(header), tuple(tuple(r) for r in rows)),
    ]
    if notes:
        blocks.append(Items(tuple(f"[{k}] {n}" for k, n in enumerate(notes, start=1))))
    if "rates" in result.files:
        blocks.append(Image(result.files["rates"], _caption(result, "rates")))
    return blocks


def _codegen_blocks(result: RunResult) -> list[Block]:
    p = result.package
    return [
        Heading("Generated C (cpfkit codegen)"),
        Paragraph(f"{len(p.files)} files, {p.size} bytes, precision {p.precision}, in "
                  f"{PACKAGE_DIR}/; {p.generator}; inputs sha256 {p.input_hash}. The same "
                  "controller code (cpf_gen.c, cpf.c) ran the simulation above. C99, libm only, no "
                  "heap, every exported symbol prefixed cpf_."),
        Table(("file", "bytes"), tuple((name, str(size)) for name, size in p.file_sizes.items())),
        Paragraph("Build and run it from the output directory:"),
        Code("\n".join(build_commands(PACKAGE_DIR))),
    ]


def _stage_blocks(result: RunResult) -> list[Block]:
    rows = [(name, f"{result.stage_seconds[name]:.2f}") for name in STAGES
            if name in result.stage_seconds]
    if "total" in result.stage_seconds:
        rows.append(("total, up to this report", f"{result.stage_seconds['total']:.2f}"))
    how = (f"the claims are checked in {result.claim_workers} worker processes while the other "
           "stages run, so their time overlaps the others'" if result.claim_workers else
           "the claims are checked in this process after the other stages")
    return [Heading("Stage times"),
            Paragraph(f"Wall time of each stage [s]; {how}. summary.json adds the time of "
                      "writing the report and the final total."),
            Table(("stage", "seconds"), tuple(rows))]


def report_blocks(result: RunResult) -> list[Block]:
    """The report of ``result``, verdict first."""
    blocks: list[Block] = [
        Heading(f"cpfkit run: {result.scenario.name}", 1),
        Paragraph("Verdict: " + result.verdict, strong=True),
    ]
    if result.failures:
        blocks.append(Items(result.failures))
    blocks += _scenario_blocks(result)
    blocks += _claim_blocks(result)
    blocks += _eigen_blocks(result)
    blocks += _simulation_blocks(result)
    blocks += _codegen_blocks(result)
    blocks += _stage_blocks(result)
    return blocks
