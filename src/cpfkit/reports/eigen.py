"""Text, JSON and Markdown views of an :class:`~cpfkit.coordination.analysis.EigenReport`.

The three formats show the same rows. JSON holds full precision; infinity is
the string ``"inf"`` and there is never a NaN. Text and Markdown round to six
significant digits and drop imaginary parts below ``1e-12 |z|``
(:data:`IMAG_RTOL`).

Text and Markdown are one layout rendered twice: :func:`eigen_layout` builds
the :class:`Section` list (titles, key/value lines, tables) from the report,
and :func:`layout_text` and :func:`layout_markdown` write it out.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from cpfkit.coordination.analysis import EigenReport
from cpfkit.coordination.certificate import RHS_DIGITS
from cpfkit.coordination.condition17 import im2_over_re
from cpfkit.errors import CpfkitError
from cpfkit.limits import (
    DENSE_CHECK_MAX_VEHICLES,
    DENSE_LAPLACIAN_MAX,
    DIRECT_MAX_VEHICLES,
    EDGES_LISTED_MAX,
    LARGE_BLOCK_MIN_VEHICLES,
    POLYNOMIAL_SHOWN_MAX,
    ROUTH_BIT_LIMIT,
    SHOW_ALL_MAX,
    SHOWN_ROWS,
    SINK_MEMBERS_LISTED,
    SINK_SETS_LISTED,
    SPECTRUM_MAX_VEHICLES,
)
from cpfkit.reports.document import Table

__all__ = ["DENSE_LAPLACIAN_MAX", "EIGENVALUE_HEADER", "LINK_FAILURE_HEADER", "Matrix",
           "ReportLayout", "Section", "eigen_layout", "eigen_report_dict", "eigen_verdict",
           "eigenvalue_rows", "exact_rows", "format_eigen_report", "layout_markdown",
           "layout_text", "link_failure_rows", "sink_sets_text", "summary_rows"]

#: Columns of :func:`eigenvalue_rows`.
EIGENVALUE_HEADER = ("k", "mu", "Im^2/Re", "lambda_1", "lambda_2")
#: Columns of :func:`link_failure_rows`.
LINK_FAILURE_HEADER = ("edge", "reachable", "max Im^2/Re", "b_max", "(17)", "coordinated")
#: Text and Markdown drop an imaginary (or real) part below this times ``max(1, |z|)``
#: (``|z|`` for the real part): LAPACK leaves ~1e-16 |z| where the exact part is 0.
IMAG_RTOL = 1e-12


# --------------------------------------------------------------------------- numbers
def _num(x: float) -> float | str:
    x = float(x)
    if math.isnan(x):  # pragma: no cover - the library never produces NaN
        raise ValueError("NaN in an eigen report")
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return x + 0.0


def _pair(z: complex) -> list[float | str]:
    return [_num(z.real), _num(z.imag)]


def _fmt(x: float) -> str:
    x = float(x)
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{x + 0.0:.6g}"


def _cfmt(z: complex) -> str:
    z = complex(z)
    if abs(z.imag) <= IMAG_RTOL * max(1.0, abs(z)):
        return _fmt(z.real)
    sign = "-" if z.imag < 0 else "+"
    if abs(z.real) <= IMAG_RTOL * abs(z):
        return f"{'-' if z.imag < 0 else ''}{_fmt(abs(z.imag))}j"
    return f"{_fmt(z.real)} {sign} {_fmt(abs(z.imag))}j"


def _yes(flag: bool | None) -> str:
    return "n/a" if flag is None else ("yes" if flag else "NO")


def _labels(values: Sequence[int]) -> str:
    return ", ".join(str(v) for v in values) if values else "none"


def _edges(edges: Sequence[tuple[int, int]]) -> str:
    return ", ".join(f"{i}:{j}" for i, j in edges) if edges else "none"


def rational_text(x: Fraction) -> str:
    """An exact rational as ``"p/q"`` (or ``"p"``), in hexadecimal beyond Python's digit limit.

    Python refuses to print integers of more than ``sys.get_int_max_str_digits()``
    decimal digits (4300 by default); an exact certificate for float gains can
    reach such denominators. Those are written ``"0x.../0x..."``, still exact
    (``int(s, 16)``), rather than raising.

    Examples
    --------
    >>> rational_text(Fraction(-3, 4)), rational_text(Fraction(2, 2**20000))[:12]
    ('-3/4', '0x1/0x800000')
    """
    limit = sys.get_int_max_str_digits()
    parts = (x.numerator, x.denominator)
    if limit and any(v.bit_length() > 3.3 * limit for v in parts):
        p, q = (f"{'-' if v < 0 else ''}0x{abs(v):x}" for v in parts)
        return p if x.denominator == 1 else f"{p}/{q}"
    return str(x)


def _poly(coeffs: Sequence[Fraction]) -> str:
    deg = len(coeffs) - 1
    terms = []
    for k, c in enumerate(coeffs):
        if c == 0:
            continue
        power = deg - k
        mono = "" if power == 0 else ("lambda" if power == 1 else f"lambda^{power}")
        mag = abs(c)
        body = rational_text(mag) if (mag != 1 or not mono) else ""
        body = f"{body} {mono}".strip() if body and mono else (body or mono)
        terms.append(("- " if c < 0 else "+ ") + body)
    text = " ".join(terms)
    return text[2:] if text.startswith("+ ") else text


# --------------------------------------------------------------------------- JSON
def _laplacian_json(report: EigenReport) -> Any:
    g = report.graph
    if g.n <= DENSE_LAPLACIAN_MAX:
        return [[_num(x) for x in row] for row in np.asarray(g.laplacian())]
    L = g.laplacian(sparse=True).tocoo()
    return {"format": "coo", "shape": [g.n, g.n],
            "entries": [[int(i) + 1, int(j) + 1, _num(v)]
                        for i, j, v in zip(L.row, L.col, L.data, strict=True) if v != 0]}


def _certification_json(report: EigenReport) -> Any:
    cert = report.certification
    if cert is None:
        return None
    return {"radius": [_num(r) for r in cert.radius], "real": cert.real.tolist(),
            "methods": dict(cert.methods), "max_radius": _num(cert.max_radius),
            "unresolved": cert.unresolved, "notes": list(cert.notes)}


def eigen_report_dict(report: EigenReport) -> dict[str, Any]:
    """The JSON form of ``report``.

    Keys: ``n``, ``laplacian`` (dense rows up to n = 500, else
    ``{"format": "coo", "shape", "entries": [[i, j, value], ...]}``, 1-based),
    ``laplacian_eigenvalues`` and ``closed_loop_eigenvalues`` (``[re, im]``
    pairs), ``globally_reachable`` (1-based), ``condition17`` (``lhs``, ``rhs``,
    ``holds``, ``certified``, ``basis``, ``rhs_bounds``, ``b_max_bounds``),
    ``certification`` (per eigenvalue ``radius`` and ``real``, the ``methods``,
    ``max_radius``, ``unresolved``, ``notes``), ``b_max``, ``a_min``,
    ``hurwitz``, ``spectral_abscissa``; then
    ``gains``, ``radii``, ``coordinated``, ``sink_components``, ``sink_sets``
    (the 1-based vertices of each sink component), ``tightness``
    and ``dense_check`` (``null`` when not computed), ``formation`` (``covered``
    and ``reason``: whether Proposition 2 covers the formation over the paths,
    ``null`` without a scenario); ``exact_certificate`` and
    ``link_failures`` only when requested.
    """
    c = report.condition17
    out: dict[str, Any] = {
        "n": report.n,
        "laplacian": _laplacian_json(report),
        "laplacian_eigenvalues": [_pair(z) for z in report.laplacian_eigenvalues],
        "globally_reachable": list(report.globally_reachable),
        "condition17": {"lhs": _num(c.lhs), "rhs": _num(c.rhs), "holds": c.holds,
                        "certified": c.certified, "basis": c.basis,
                        "rhs_bounds": (None if c.rhs_bounds is None
                                       else [_num(v) for v in c.rhs_bounds]),
                        "b_max_bounds": (None if c.b_max_bounds is None
                                         else [_num(v) for v in c.b_max_bounds])},
        "certification": _certification_json(report),
        "b_max": _num(c.b_max),
        "a_min": _num(c.a_min),
        "closed_loop_eigenvalues": [_pair(z) for z in report.closed_loop_eigenvalues],
        "hurwitz": report.hurwitz,
        "spectral_abscissa": _num(report.spectral_abscissa),
        "gains": {"a": _num(report.gains.a), "b": _num(report.gains.b)},
        "radii": [_num(float(r)) for r in report.radii],
        "coordinated": report.coordinated,
        "sink_components": report.sink_components,
        "sink_sets": [list(members) for members in report.sink_sets],
        "tightness": None,
        "dense_check": None,
        "formation": (None if report.formation is None else
                      {"covered": report.formation.covered, "reason": report.formation.reason}),
        "guaranteed_rate": _num(report.guaranteed_rate),
        "rate": None if report.rate is None else {
            "alpha": _num(report.rate.alpha), "a": _num(report.rate.a),
            "b_interval": (None if report.rate.b_interval is None
                           else [_num(v) for v in report.rate.b_interval]),
            "reason": report.rate.reason},
    }
    t = report.tightness
    if t is not None:
        out["tightness"] = {"b_below": _num(t.b_below), "abscissa_below": _num(t.abscissa_below),
                            "b_above": _num(t.b_above), "abscissa_above": _num(t.abscissa_above),
                            "tight": t.tight}
    d = report.dense_check
    if d is not None:
        out["dense_check"] = {
            "identity_residual": _num(d.identity_residual),
            "closed_loop_deviation": (None if d.closed_loop_deviation is None
                                      else _num(d.closed_loop_deviation)),
            "assembled_abscissa": (None if d.assembled_abscissa is None
                                   else _num(d.assembled_abscissa)),
            "zero_multiplicity": d.lin_lemma.multiplicity,
            "lin_lemma_consistent": d.lin_lemma.consistent,
        }
    e = report.exact
    if e is not None:
        out["exact_certificate"] = {
            "method": e.method, "attempted": e.attempted, "reason": e.reason,
            "max_vehicles": e.max_vehicles, "hurwitz": e.hurwitz,
            "unstable_roots": e.unstable_roots, "zero_multiplicity": e.zero_multiplicity,
            "characteristic_polynomial": (None if e.characteristic_polynomial is None else
                                          [rational_text(x) for x in
                                           e.characteristic_polynomial]),
            "routh_first_column": (None if e.routh_first_column is None else
                                   [rational_text(x) for x in e.routh_first_column]),
            "identities": e.identities, "spectrum_identity": e.spectrum_identity,
            "real_spectrum": e.real_spectrum,
            "rhs": None if e.rhs is None else _num(e.rhs),
            "b_max": None if e.b_max is None else _num(e.b_max),
            "a_min": None if e.a_min is None else _num(e.a_min),
        }
    lf = report.link_failures
    if lf is not None:
        out["link_failures"] = {
            "failures": [{"edge": list(f.edge), "weight": _num(f.weight),
                          "globally_reachable": f.globally_reachable, "rhs": _num(f.rhs),
                          "b_max": _num(f.b_max), "holds": f.holds, "certified": f.certified,
                          "b_max_bounds": (None if f.b_max_bounds is None
                                           else [_num(v) for v in f.b_max_bounds]),
                          "stable": f.stable}
                         for f in lf.failures],
            "critical": [list(edge) for edge in lf.critical],
            "skipped": lf.skipped or None,
        }
    return out


# --------------------------------------------------------------------------- rows
def _abscissa_text(abscissa: float) -> str:
    """The spectral abscissa with what it means for the coordination errors."""
    if abscissa < 0:
        return f"{_fmt(abscissa)} (slowest decay rate {_fmt(-abscissa)} 1/s)"
    if abscissa > 0:
        return f"{_fmt(abscissa)} (unstable: errors grow like exp({_fmt(abscissa)} t))"
    return f"{_fmt(abscissa)} (not asymptotically stable: no decay)"


def _bounds_text(bounds: tuple[float, float] | None, value: float) -> str:
    """`` (proven in [lo, hi])`` when the bounds are wider than the printed digits."""
    if bounds is None or _fmt(bounds[0]) == _fmt(value) == _fmt(bounds[1]):
        return ""
    return f" (proven in [{_fmt(bounds[0])}, {_fmt(bounds[1])}])"


def _holds_text(holds: bool, certified: bool, basis: str) -> str:
    if not certified:
        why = "a large block's search" if basis == "sparse" else "eigenvalue clusters"
        return f"{_yes(holds)} in floating point only: NOT certified ({why})"
    return _yes(holds) + {"exact": " (proven exactly)",
                          "sparse": " (certain: see the large blocks)"}.get(
        basis, " (proven by eigenvalue enclosures)")


def certification_text(report: EigenReport) -> str:
    """One line on how the Laplacian eigenvalues were decided, and how accurately."""
    cert = report.certification
    if cert is None:
        return "floating point"
    names = {"single": "one-vehicle", "symmetric": "symmetric",
             "exact": "exact (charpoly over Q, squarefree, isolated roots)",
             "enclosure": "LAPACK + residual enclosure",
             "sparse": "sparse (large blocks)"}
    text = ", ".join(f"{names.get(m, m)}: {k}" for m, k in cert.methods)
    if any(m != "sparse" for m, _ in cert.methods):
        text += f"; dense blocks within {cert.max_radius:.1e}"
    if cert.unresolved:
        text += f"; {cert.unresolved} in overlapping clusters (NOT certified)"
    return text


def summary_rows(report: EigenReport) -> list[tuple[str, str]]:
    c = report.condition17
    g = report.graph
    rows = [
        ("vehicles n / edges m", f"{g.n} / {g.m}"),
        ("gains a, b", f"{_fmt(report.gains.a)}, {_fmt(report.gains.b)}"),
        ("globally reachable vertices", _labels(report.globally_reachable)),
        ("sink components of the SCC condensation",
         f"{report.sink_components}: {sink_sets_text(report)}"),
    ]
    if report.dense_check is not None:
        lin = report.dense_check.lin_lemma
        rows.append(("n - rank(L) (Lin's lemma)",
                     f"{lin.multiplicity} ({'consistent' if lin.consistent else 'INCONSISTENT'})"))
    crit = "" if c.critical is None else f" at mu = {_cfmt(c.critical)}"
    if report.certification is not None:
        rows.append(("eigenvalues of L decided by", certification_text(report)))
    rows += [
        ("(17) lhs  a^2/b", _fmt(c.lhs)),
        ("(17) rhs  max Im(mu)^2/Re(mu), mu != 0", _fmt(c.rhs) + crit + _bounds_text(
            c.rhs_bounds, c.rhs)),
        ("(17) holds", _holds_text(c.holds, c.certified, c.basis)),
        (f"b_max (largest b for a = {_fmt(report.gains.a)})",
         _fmt(c.b_max) + (" (every mu is real)" if math.isinf(c.b_max) and c.certified else "")
         + _bounds_text(c.b_max_bounds, c.b_max)),
        (f"a_min (smallest a for b = {_fmt(report.gains.b)})", _fmt(c.a_min)),
        ("closed loop A_cl (20) Hurwitz", _yes(report.hurwitz)),
        ("spectral abscissa max Re(lambda)", _abscissa_text(report.spectral_abscissa)),
        ("guaranteed rate -max Re(lambda) (C5)", _fmt(report.guaranteed_rate) + " 1/s"),
    ]
    m = report.rate
    if m is not None:
        rows.append((f"b for rate {_fmt(m.alpha)} with a = {_fmt(m.a)} (C5)",
                     f"{_fmt(m.b_interval[0])} < b < {_fmt(m.b_interval[1])}"
                     if m.b_interval is not None else f"none: {m.reason}"))
    t = report.tightness
    if t is not None:
        rows.append(("tightness: abscissa at b_max (1 -/+ 1e-6)",
                     f"{_fmt(t.abscissa_below)} / {_fmt(t.abscissa_above)} "
                     f"({'tight' if t.tight else 'NOT tight'})"))
    d = report.dense_check
    if d is not None:
        rows.append(("dense cross-check: (13)-(14) residual",
                     f"{d.identity_residual:.1e}"))
        rows.append(("dense cross-check: eig(A_cl) vs mu-roots",
                     "skipped (A_cl overflows float64)" if d.closed_loop_deviation is None
                     else f"{d.closed_loop_deviation:.1e}"))
    else:
        rows.append(("dense cross-check", f"skipped (n > {DENSE_CHECK_MAX_VEHICLES})"))
    return rows


def eigenvalue_rows(report: EigenReport) -> tuple[list[tuple[str, ...]], int]:
    """Rows (k, mu, Im^2/Re, lambda_1, lambda_2) and how many were left out."""
    a = report.gains.a
    values = report.laplacian_eigenvalues
    zero = report.structural_zero
    pairs = report.closed_loop_roots
    rows: list[tuple[str, ...]] = []
    pair_index = 0
    first_zero = True
    ratios = np.zeros(values.size)
    ratios[~zero] = im2_over_re(values[~zero])
    for k, mu in enumerate(values):
        if zero[k] and first_zero:
            first_zero = False
            rows.append((str(k + 1), "0 (structural)", "-", f"{_fmt(-a)} (= -a)", ""))
            continue
        l1, l2 = pairs[pair_index]
        pair_index += 1
        label = "0 (structural)" if zero[k] else _cfmt(mu)
        rows.append((str(k + 1), label, "-" if zero[k] else _fmt(ratios[k]), _cfmt(l1),
                     _cfmt(l2)))
    if report.n <= SHOW_ALL_MAX:
        return rows, 0
    keep = sorted(np.argsort(-ratios, kind="stable")[:SHOWN_ROWS].tolist())
    return [rows[k] for k in keep], len(rows) - len(keep)


def exact_rows(report: EigenReport) -> list[tuple[str, str]]:
    e = report.exact
    if e is None:
        return []
    if not e.attempted:
        return [("status", f"not attempted: {e.reason}")]
    rows = [("n - rank(L) over the rationals", str(e.zero_multiplicity))]
    chi = e.characteristic_polynomial or ()
    rows.append(("characteristic polynomial of A_cl",
                 _poly(chi) if len(chi) <= POLYNOMIAL_SHOWN_MAX
                 else f"degree {len(chi) - 1} (in --format json)"))
    if e.routh_first_column is not None:
        col = e.routh_first_column
        shown = ", ".join(rational_text(x) for x in col) if len(col) <= POLYNOMIAL_SHOWN_MAX else \
            f"{len(col)} entries, {sum(x > 0 for x in col)} positive"
        rows.append(("Routh first column", shown))
    rows.append(("exact verdict", "n/a" if e.hurwitz is None else
                 ("Hurwitz" if e.hurwitz else "NOT Hurwitz"
                  + ("" if e.unstable_roots is None else
                     f" ({e.unstable_roots} roots with Re > 0)")
                  + ("" if e.unstable_roots is not None else " (a zero pivot: a root on or "
                     "right of the imaginary axis)"))))
    if e.rhs is not None:
        rows.append(("every eigenvalue of L real (exact count)",
                     "yes" if e.real_spectrum else "no"))
        rows.append((f"(17) rhs from {RHS_DIGITS}-digit roots of p_L11", _fmt(e.rhs)))
        rows.append(("b_max / a_min from it", f"{_fmt(e.b_max)} / {_fmt(e.a_min)}"))
    rows.append(("identities (13)-(14) exactly", _yes(e.identities)))
    rows.append(("charpoly of assembled A_cl equals it", _yes(e.spectrum_identity)))
    if e.reason:
        rows.append(("notes", e.reason))
    rows.append(("limits", f"n <= {e.max_vehicles}; Routh array <= {ROUTH_BIT_LIMIT:.0e} bits; "
                           f"direct check n <= {DIRECT_MAX_VEHICLES}; rhs refinement "
                           f"n <= {SPECTRUM_MAX_VEHICLES}"))
    return rows


def link_failure_rows(report: EigenReport) -> list[tuple[str, ...]]:
    lf = report.link_failures
    if lf is None:
        return []
    return [(f"{f.edge[0]}:{f.edge[1]}", _yes(f.globally_reachable), _fmt(f.rhs),
             _fmt(f.b_max) + _bounds_text(f.b_max_bounds, f.b_max),
             _yes(f.holds) + ("" if f.certified else " (NOT certified)"),
             "yes" if f.stable else "NO (critical)") for f in lf.failures]


def sink_sets_text(report: EigenReport, limit: int = SINK_SETS_LISTED) -> str:
    """The sink components as ``{1, 2}, {3, 4}`` (the first ``limit``, then a count).

    Examples
    --------
    >>> from cpfkit.coordination import eigen_report
    >>> from cpfkit.graph import Digraph
    >>> sink_sets_text(eigen_report(Digraph.from_edges([[1, 2], [2, 1], [3, 4], [4, 3]]), 2, 1))
    '{1, 2}, {3, 4}'
    """
    def one(members: tuple[int, ...]) -> str:
        shown = ", ".join(str(v) for v in members[:SINK_MEMBERS_LISTED])
        more = f", ... ({len(members)} vertices)" if len(members) > SINK_MEMBERS_LISTED else ""
        return "{" + shown + more + "}"

    sets = report.sink_sets
    text = ", ".join(one(m) for m in sets[:limit])
    return text + (f" and {len(sets) - limit} more" if len(sets) > limit else "")


def formation_text(report: EigenReport) -> str:
    """One sentence on whether Proposition 2 covers the formation over the scenario's paths."""
    f = report.formation
    if f is None:
        return ""
    return ("paths: " if f.covered else "paths: NOT COVERED, ") + f.reason


def eigen_verdict(report: EigenReport, exit_code: bool = True) -> str:
    """The verdict line of ``cpfkit eigen``, with its exit code unless ``exit_code`` is False."""
    c = report.condition17
    exact = report.exact_verdict
    if not report.globally_reachable:
        text = (f"NOT coordinated: no globally reachable vertex; the {report.sink_components} "
                f"sink components {sink_sets_text(report)} hear no one outside themselves and "
                "cannot agree on xi, so Proposition 2 does not apply")
    elif report.coordinated:
        how = (" (exact certificate)" if exact is not None else
               " (proven exactly)" if c.basis == "exact" else
               " (certain by the large blocks' analysis)" if c.basis == "sparse" else
               " (proven by eigenvalue enclosures)")
        text = f"coordinated: a globally reachable vertex exists and (17) holds{how}"
    elif not c.certified and exact is None:
        why = ("the sparse search of a large block is a heuristic" if c.basis == "sparse"
               else "eigenvalue clusters overlap")
        text = ("NOT certified: (17) " + ("holds" if c.holds else "fails") + " in floating "
                f"point, but {why}: its rhs is only known to lie in [{_fmt(c.rhs_bounds[0])}, "
                f"{_fmt(c.rhs_bounds[1])}], against a^2/b = {_fmt(c.lhs)}"
                + ("; --exact decides it for n <= 64" if report.n <= 64 else ""))
    elif exact is False and c.holds:
        text = ("NOT coordinated: the exact certificate refutes (17), which holds in floating "
                "point only within rounding of the boundary")
    else:
        text = (f"NOT coordinated: (17) fails, a^2/b = {_fmt(c.lhs)} <= {_fmt(c.rhs)}; use "
                f"b < {_fmt(c.b_max)} or a > {_fmt(c.a_min)}")
    if not exit_code:
        return text
    return text + (" (exit 0)" if report.coordinated else " (exit 1)")


# --------------------------------------------------------------------------- section model
@dataclass(frozen=True)
class Matrix:
    """A matrix of formatted cells under a caption (L in the text view of small fleets)."""

    caption: str
    cells: tuple[tuple[str, ...], ...]


@dataclass(frozen=True)
class Section:
    """One section of the text and Markdown views of an eigen report.

    Attributes
    ----------
    title : str
        ``""`` for the opening section (under the report's title).
    caption : str
        What the section shows, in one line (``""`` for none).
    lines : tuple of (str, str)
        Key/value lines.
    blocks : tuple of Matrix or Table
        Matrices and tables, in order.
    notes : tuple of str
        Remarks after the blocks.
    """

    title: str = ""
    caption: str = ""
    lines: tuple[tuple[str, str], ...] = ()
    blocks: tuple[Matrix | Table, ...] = ()
    notes: tuple[str, ...] = ()


@dataclass(frozen=True)
class ReportLayout:
    """The text and Markdown views as data: a title, sections and the verdict."""

    title: str
    sections: tuple[Section, ...]
    verdict: str


def _laplacian_matrix(report: EigenReport) -> Matrix:
    cells = tuple(tuple(_fmt(x) for x in row) for row in np.asarray(report.graph.laplacian()))
    return Matrix("Laplacian L = D - A (D = out-degree)", cells)


def eigen_layout(report: EigenReport) -> ReportLayout:
    """Lay out ``report`` once for :func:`format_eigen_report`'s text and Markdown views.

    Examples
    --------
    >>> from cpfkit.coordination import eigen_report
    >>> from cpfkit.graph import Digraph
    >>> layout = eigen_layout(eigen_report(Digraph.from_edges([[1, 2], [2, 1]]), 2, 1))
    >>> [s.title for s in layout.sections]
    ['', 'Eigenvalues']
    """
    g = report.graph
    edges = g.edge_list()
    opening = Section(
        lines=(("edges i:j (vehicle i receives from j)",
                _edges(edges) if len(edges) <= EDGES_LISTED_MAX else f"{len(edges)} edges"),),
        blocks=((_laplacian_matrix(report),) if g.n <= SHOW_ALL_MAX else ())
        + (Table(("quantity", "value"), tuple(summary_rows(report))),),
        notes=(() if report.formation is None else (formation_text(report),)))
    rows, hidden = eigenvalue_rows(report)
    sections = [opening, Section(
        "Eigenvalues", "mu in sigma(L); lambda_1,2 roots of lambda^2 + a lambda + b mu "
                       "(eigenvalues of A_cl)",
        blocks=(Table(EIGENVALUE_HEADER, tuple(rows)),),
        notes=((f"... {hidden} more rows (largest Im^2/Re shown; all in --format json)",)
               if hidden else ())
        + ((f"the large blocks contribute only the eigenvalues their sparse analysis computed: "
            f"{report.laplacian_eigenvalues.size} of {report.n} in all",)
           if report.laplacian_eigenvalues.size < report.n else ()))]
    cert = report.certification
    if cert is not None and cert.large:
        sections.append(Section(
            "Large blocks (sparse analysis, no dense matrix)",
            "each strongly connected block of at least "
            f"{LARGE_BLOCK_MIN_VEHICLES} vehicles: the eigenvalues that decide (17) and the "
            "abscissa, and what they guarantee",
            lines=tuple((f"block of {size} vehicles", f"{method}. {guarantee}")
                        for size, method, guarantee in cert.large)))
    if report.exact is not None:
        sections.append(Section("Exact certificate", report.exact.method,
                                blocks=(Table(("item", "value"), tuple(exact_rows(report))),)))
    lf = report.link_failures
    if lf is not None:
        title = "Link failures (one edge removed at a time)"
        if lf.skipped:
            sections.append(Section(title, notes=(lf.skipped,)))
        else:
            sections.append(Section(
                title, blocks=(Table(LINK_FAILURE_HEADER, tuple(link_failure_rows(report))),),
                notes=(f"critical links: {_edges(lf.critical)}",)))
    return ReportLayout(f"cpfkit eigen: {g.n} vehicles, coordination by Proposition 2 "
                        "(eqs. 12-20)",
                        tuple(sections), eigen_verdict(report))


# --------------------------------------------------------------------------- renderers
def _table(header: Sequence[str], rows: Sequence[Sequence[str]], indent: str = "  ") -> list[str]:
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(len(header))]
    lines = [indent + "  ".join(h.ljust(w) for h, w in zip(header, widths, strict=True)).rstrip()]
    lines.append(indent + "  ".join("-" * w for w in widths))
    lines += [indent + "  ".join(str(c).ljust(w) for c, w in zip(r, widths, strict=True)).rstrip()
              for r in rows]
    return lines


def _matrix_lines(matrix: Matrix, indent: str = "    ") -> list[str]:
    width = max(len(c) for row in matrix.cells for c in row)
    return [indent + "  ".join(c.rjust(width) for c in row) for row in matrix.cells]


def _text_section(section: Section) -> list[str]:
    lines = []
    if section.title:
        title = section.title[0].lower() + section.title[1:]
        lines.append(f"{title}: {section.caption}" if section.caption else f"{title}:")
    lines += [f"{key}: {value}" for key, value in section.lines]
    for block in section.blocks:
        if isinstance(block, Matrix):
            lines += [f"{block.caption}:", *_matrix_lines(block)]
        else:
            if len(lines) > bool(section.title):  # a blank line after the section's own lines
                lines.append("")
            lines += _table(block.header, block.rows)
    lines += [f"  {note}" for note in section.notes]
    return lines


def layout_text(layout: ReportLayout) -> str:
    """The text view: the title, the sections (tables indented) and the verdict line."""
    lines = [layout.title]
    for section in layout.sections:
        lines += ["", *_text_section(section)]
    lines += ["", f"verdict: {layout.verdict}"]
    return "\n".join(lines)


def _md_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    def cell(x: str) -> str:
        return str(x).replace("|", "\\|")

    return (["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
            + ["| " + " | ".join(cell(c) for c in r) + " |" for r in rows])


def _capital(text: str) -> str:
    return text[:1].upper() + text[1:]


def _md_section(section: Section) -> list[list[str]]:
    """The paragraphs of one section (each a list of lines; blank lines go between them).

    Key/value lines and notes become paragraphs, which start with a capital.
    """
    parts: list[list[str]] = []
    if section.title:
        parts.append([f"### {section.title}"])
    if section.caption:
        parts.append([section.caption])
    parts += [[f"{_capital(key)}: {value}"] for key, value in section.lines]
    for block in section.blocks:
        if isinstance(block, Matrix):
            parts.append([f"{block.caption}:", "", "```", *_matrix_lines(block, ""), "```"])
        else:
            parts.append(_md_table(block.header, block.rows))
    parts += [[_capital(note)] for note in section.notes]
    return parts


def layout_markdown(layout: ReportLayout) -> str:
    """The Markdown view: a level-2 title, a level-3 heading per section, the verdict in bold."""
    parts = [[f"## {layout.title}"]]
    for section in layout.sections:
        parts += _md_section(section)
    parts.append([f"**Verdict:** {layout.verdict}"])
    return "\n\n".join("\n".join(part) for part in parts)


def format_eigen_report(report: EigenReport, fmt: str = "text") -> str:
    """Format ``report`` as ``"text"`` (a table), ``"json"`` or ``"markdown"``.

    Text and Markdown render the same :func:`eigen_layout`; JSON is
    :func:`eigen_report_dict`.

    Examples
    --------
    >>> from cpfkit.coordination import eigen_report
    >>> from cpfkit.graph import Digraph
    >>> r = eigen_report(Digraph.from_edges([[1, 2], [2, 1]]), 2, 1)
    >>> json.loads(format_eigen_report(r, "json"))["b_max"]
    'inf'
    """
    if fmt == "json":
        return json.dumps(eigen_report_dict(report), indent=2, allow_nan=False)
    if fmt == "markdown":
        return layout_markdown(eigen_layout(report))
    if fmt == "text":
        return layout_text(eigen_layout(report))
    raise CpfkitError(f"format must be text, json or markdown, got {fmt!r}")
