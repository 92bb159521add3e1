"""The eigen-analysis report of a fleet's communication graph and gains (Proposition 2).

:func:`eigen_report` gathers the graph facts (SCCs, globally reachable
vertices, Lin's lemma), the Laplacian spectrum, condition (17) with its gain
margins, the closed-loop eigenvalues of (20) and, on request, the exact
certificate and the single-link-failure analysis into one frozen
:class:`EigenReport`. Formatting it is the job of :mod:`cpfkit.reports.eigen`.

Scaling: the spectrum comes from the SCC blocks of L and the closed-loop
eigenvalues from the roots of ``lambda^2 + a lambda + b mu``, so no dense
``n x n`` or ``(2n - 1) x (2n - 1)`` matrix is formed. For
``n <=`` :data:`DENSE_CHECK_MAX_VEHICLES` the report also assembles F, L11 and
``A_cl`` densely and cross-checks (``dense_check``): the identities (13)-(14),
the eigenvalues of the assembled ``A_cl`` against those from the mu, and
``n - rank(L)`` against the sink components (Lin's lemma). Larger fleets skip
these dense checks.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.optimize import linear_sum_assignment

from cpfkit._arrays import readonly
from cpfkit.coordination.certificate import ExactCertificate, exact_certificate
from cpfkit.coordination.closed_loop import (
    closed_loop_eigenvalues,
    closed_loop_matrix,
    is_hurwitz,
    quadratic_roots,
    spectral_abscissa,
)
from cpfkit.coordination.condition17 import Condition17, Tightness, condition17_of, tightness
from cpfkit.coordination.decomposition import decomposition, identity_residuals
from cpfkit.coordination.gains import CoordinationGains
from cpfkit.coordination.large_block import (
    LargeBlockAnalysis,
    large_block_analysis,
    sparse_block_laplacian,
)
from cpfkit.coordination.link_failure import LinkFailureReport
from cpfkit.coordination.link_failure import link_failures as link_failure_report
from cpfkit.coordination.radii import path_radii
from cpfkit.coordination.rate import RateMargin, rate_margin
from cpfkit.errors import GainsError
from cpfkit.graph.digraph import Digraph
from cpfkit.graph.reachability import LinLemma, globally_reachable_vertices, lin_lemma_check
from cpfkit.graph.spectrum import (
    BlockStructure,
    SpectrumCertification,
    block_structure,
    l11_eigenvalues,
    laplacian_spectrum,
)
from cpfkit.limits import DENSE_CHECK_MAX_VEHICLES, LARGE_BLOCK_MIN_VEHICLES

if TYPE_CHECKING:
    from cpfkit.symbolic.path_family import FormationCoverage

__all__ = ["DENSE_CHECK_MAX_VEHICLES", "DenseCheck", "EigenReport", "eigen_report",
           "matched_deviation"]


def matched_deviation(x: np.ndarray, y: np.ndarray) -> float:
    """Largest ``|x_i - y_pi(i)|`` under the matching ``pi`` that minimizes the total distance.

    Compares two multisets of complex numbers (eigenvalues) without relying
    on a sort order.

    Examples
    --------
    >>> matched_deviation(np.array([1, 2j]), np.array([2j, 1.1]))
    0.10000000000000009
    """
    x, y = np.asarray(x, dtype=complex), np.asarray(y, dtype=complex)
    if x.size != y.size:
        return float("inf")
    if x.size == 0:
        return 0.0
    cost = np.abs(x[:, None] - y[None, :])
    rows, cols = linear_sum_assignment(cost)
    return float(np.max(cost[rows, cols]))


@dataclass(frozen=True)
class DenseCheck:
    """Cross-checks with the dense matrices (small fleets only).

    Attributes
    ----------
    identity_residual : float
        Largest residual of the identities (13)-(14) in floating point.
    closed_loop_deviation : float or None
        Largest distance between the eigenvalues of the assembled ``A_cl`` and
        those obtained from the mu (optimal matching); None when the entries
        of the assembled matrix overflow float64.
    assembled_abscissa : float or None
        Spectral abscissa of the assembled ``A_cl``.
    lin_lemma : LinLemma
        Sink components against the numerical ``n - rank(L)``.
    """

    identity_residual: float
    closed_loop_deviation: float | None
    assembled_abscissa: float | None
    lin_lemma: LinLemma


@dataclass(frozen=True, repr=False)
class EigenReport:
    """Everything ``cpfkit eigen`` reports (arrays are read-only).

    Attributes
    ----------
    graph : Digraph
    gains : CoordinationGains
    radii : tuple of Fraction
        ``R_i`` (they change ``A_cl`` but not its eigenvalues).
    laplacian_eigenvalues : numpy.ndarray of complex, shape (n,)
        Sorted; the structural zeros (one per sink component) are exact.
    structural_zero : numpy.ndarray of bool, shape (n,)
    sink_components : int
    sink_sets : tuple of tuple of int
        The 1-based vertices of each sink component of the SCC condensation,
        sorted: groups that hear nobody outside themselves. With more than
        one, the groups cannot agree on xi (no globally reachable vertex).
    globally_reachable : tuple of int
        1-based, empty when there is none.
    condition17 : Condition17
    closed_loop_eigenvalues : numpy.ndarray of complex, shape (2n - 1,)
        Sorted: ``-a`` and the roots below.
    closed_loop_roots : numpy.ndarray of complex, shape (n - 1, 2)
        The two roots of ``lambda^2 + a lambda + b mu`` for each ``mu`` of
        :attr:`l11_eigenvalues` (same order), larger modulus first.
    hurwitz : bool
    spectral_abscissa : float
    tightness : Tightness or None
        None when ``b_max`` is infinite.
    dense_check : DenseCheck or None
        None when ``n > DENSE_CHECK_MAX_VEHICLES``.
    exact : ExactCertificate or None
        Only when requested.
    link_failures : LinkFailureReport or None
        Only when requested.
    formation : FormationCoverage or None
        Whether the paths keep C = diag(1/R_i) constant, so that Proposition 2
        covers the formation (given with a scenario; None for a bare graph).
    rate : RateMargin or None
        With a target rate alpha: the interval of b (for the given a) that puts
        every eigenvalue of A_cl left of -alpha (claim C5).
    certification : SpectrumCertification or None
        What is proven about :attr:`laplacian_eigenvalues` (enclosure radii,
        proven-real flags, clusters, the methods).
    """

    graph: Digraph
    gains: CoordinationGains
    radii: tuple[Fraction, ...]
    laplacian_eigenvalues: np.ndarray
    structural_zero: np.ndarray
    sink_components: int
    sink_sets: tuple[tuple[int, ...], ...]
    globally_reachable: tuple[int, ...]
    condition17: Condition17
    closed_loop_eigenvalues: np.ndarray
    closed_loop_roots: np.ndarray
    hurwitz: bool
    spectral_abscissa: float
    tightness: Tightness | None
    dense_check: DenseCheck | None
    exact: ExactCertificate | None
    link_failures: LinkFailureReport | None
    formation: FormationCoverage | None = None
    rate: RateMargin | None = None
    certification: SpectrumCertification | None = None

    @property
    def n(self) -> int:
        """Number of vehicles."""
        return self.graph.n

    @property
    def guaranteed_rate(self) -> float:
        """``-max Re(lambda)`` over A_cl: the coordination errors decay at least like
        ``e^(-rate t)`` (up to polynomial factors of a defective eigenvalue); <= 0 when
        A_cl is not Hurwitz."""
        return -self.spectral_abscissa

    @property
    def l11_eigenvalues(self) -> np.ndarray:
        """sigma(L11): the Laplacian spectrum without one structural zero."""
        return l11_eigenvalues(self.laplacian_eigenvalues, self.structural_zero)

    @property
    def exact_verdict(self) -> bool | None:
        """The exact Hurwitz verdict, when a certificate was computed and completed."""
        return None if self.exact is None else self.exact.hurwitz

    @property
    def condition17_holds(self) -> bool:
        """Whether (17) holds, as far as it is proven.

        With a globally reachable vertex and a completed exact certificate it is
        decided by the certificate (given such a vertex, (17) is equivalent to
        the Hurwitz property, claims C2-C3). Otherwise it is
        :attr:`Condition17.holds`, which is proven (exactly, or by the
        eigenvalues' enclosures) unless :attr:`Condition17.certified` is False:
        then it is False here, since an unproven "holds" is no verdict.
        """
        exact = self.exact_verdict
        if self.globally_reachable and exact is not None:
            return exact
        return self.condition17.holds and self.condition17.certified

    @property
    def coordinated(self) -> bool:
        """A globally reachable vertex exists and (17) is proven to hold (Proposition 2)."""
        return bool(self.globally_reachable) and self.condition17_holds

    def plot(self, figure: Any = None) -> Any:
        """Draw the eigenvalues and the abscissa against b (see ``plot_eigen_report``).

        Returns
        -------
        cpfkit.reports.eigen_plot.EigenPlot
            The figure and its artists.
        """
        from cpfkit.reports.eigen_plot import plot_eigen_report

        return plot_eigen_report(self, figure=figure)

    def __repr__(self) -> str:
        c = self.condition17
        verdict = "coordinated" if self.coordinated else "NOT coordinated"
        reachable = list(self.globally_reachable) or "none"
        return (f"<EigenReport n={self.n}: {verdict}; globally reachable {reachable}; (17) "
                f"a^2/b = {c.lhs:.6g} {'>' if c.holds else '<='} {c.rhs:.6g}; b_max "
                f"{c.b_max:.6g}; spectral abscissa {self.spectral_abscissa:.6g}>")


def eigen_report(graph: Digraph, a: Any, b: Any = None, radii: Sequence[Any] | None = None,
                 exact: bool = False, link_failures: bool = False,
                 formation: FormationCoverage | None = None,
                 target_rate: float | None = None) -> EigenReport:
    """Analyse coordination over ``graph`` with gains ``a``, ``b`` (Proposition 2).

    Parameters
    ----------
    graph : Digraph
    a, b : float or Fraction, or a CoordinationGains and None
        The gains of (16)-(18), > 0: two numbers, or ``a`` a
        :class:`CoordinationGains` (whose exact values are used) and no ``b``.
    radii : sequence of numbers, optional
        ``R_i`` (default 1).
    exact : bool, optional
        Add the exact Hurwitz certificate (:mod:`cpfkit.coordination.certificate`).
    link_failures : bool, optional
        Add the single-link-failure analysis.
    formation : FormationCoverage, optional
        What the paths of a scenario mean for Proposition 2
        (:attr:`~cpfkit.simulation.scenario.Scenario.formation`), to be reported.
    target_rate : float, optional
        alpha > 0: add the interval of b that puts every eigenvalue of A_cl left of
        -alpha for the given a (:func:`~cpfkit.coordination.rate.rate_margin`, claim C5).

    Returns
    -------
    EigenReport

    Examples
    --------
    >>> r = eigen_report(Digraph.from_edges([[1, 2], [2, 3], [3, 1]]), 2, 1)
    >>> r.globally_reachable, r.condition17.rhs.__round__(12), r.condition17.b_max.__round__(9)
    ((1, 2, 3), 0.5, 8.0)
    >>> r.hurwitz, round(r.spectral_abscissa, 12), r.coordinated
    (True, -0.5, True)
    >>> eigen_report(Digraph.from_edges([[1, 2], [2, 1]]), CoordinationGains(2, 1)).sink_sets
    ((1, 2),)
    """
    if isinstance(a, CoordinationGains):
        if b is not None:
            raise GainsError(f"eigen_report takes a CoordinationGains or a and b, got b = {b!r} "
                             "as well")
        gains = a
    else:
        if b is None:
            raise GainsError("eigen_report needs the gain b (or a CoordinationGains)")
        gains = CoordinationGains(a, b)
    R = path_radii(radii, graph.n)
    structure = block_structure(graph)
    spectrum = laplacian_spectrum(graph, structure, large_blocks(graph, structure, gains))
    comps = spectrum.components
    reachable = globally_reachable_vertices(graph, comps)
    cond = condition17_of(spectrum, gains.a_exact, gains.b_exact)
    l11 = spectrum.l11_eigenvalues
    l1, l2 = quadratic_roots(l11, gains.a, gains.b)
    closed = closed_loop_eigenvalues(l11, gains.a, gains.b)
    abscissa = spectral_abscissa(closed)
    hurwitz = is_hurwitz(closed)
    for _, found in spectrum.large:  # the rightmost eigenvalues of each large block's M
        abscissa = max(abscissa, found.abscissa)
        hurwitz = hurwitz and found.hurwitz
    if cond.certified:
        # proven: A_cl is Hurwitz exactly when L11 has no zero eigenvalue (a globally
        # reachable vertex, Lin's lemma) and (17) holds (claims C2-C4)
        hurwitz = (comps.sink_count == 1) and cond.holds
        if not hurwitz and abscissa < 0:  # the float abscissa is within rounding of 0
            abscissa = 0.0
    dense = None
    if graph.n <= DENSE_CHECK_MAX_VEHICLES:
        d = decomposition(graph)
        with np.errstate(over="ignore", invalid="ignore"):
            A = closed_loop_matrix(d, gains.a, gains.b, R)
        deviation = abscissa_assembled = None
        if np.all(np.isfinite(A)):
            assembled = np.linalg.eigvals(A)
            deviation = matched_deviation(assembled, closed)
            abscissa_assembled = spectral_abscissa(assembled)
        dense = DenseCheck(max(identity_residuals(d).values()), deviation, abscissa_assembled,
                           lin_lemma_check(graph))
    return EigenReport(
        graph=graph, gains=gains, radii=R,
        laplacian_eigenvalues=readonly(spectrum.eigenvalues),
        structural_zero=readonly(spectrum.structural_zero),
        sink_components=comps.sink_count,
        sink_sets=tuple(sorted(comps.members(int(k)) for k in np.flatnonzero(comps.sink))),
        globally_reachable=reachable,
        condition17=cond,
        closed_loop_eigenvalues=readonly(closed),
        closed_loop_roots=readonly(np.column_stack([l1, l2])),
        hurwitz=hurwitz,
        spectral_abscissa=abscissa,
        tightness=tightness(l11, gains.a, cond.b_max),
        dense_check=dense,
        exact=exact_certificate(graph, gains, R) if exact else None,
        link_failures=(link_failure_report(graph, gains.a_exact, gains.b_exact, spectrum)
                       if link_failures else None),
        formation=formation,
        rate=None if target_rate is None else rate_margin(l11, float(gains.a),
                                                          _target(target_rate)),
        certification=spectrum.certification())


def large_blocks(graph: Digraph, structure: BlockStructure, gains: CoordinationGains
                 ) -> dict[int, LargeBlockAnalysis]:
    """The sparse analyses of the components of at least ``LARGE_BLOCK_MIN_VEHICLES`` vehicles.

    Raises :class:`~cpfkit.errors.LimitError` up front for a block that no sparse
    route fits (see :func:`~cpfkit.coordination.large_block.plan_large_block`).
    """
    sizes = structure.sizes()
    out = {}
    for c in np.flatnonzero(sizes >= LARGE_BLOCK_MIN_VEHICLES).tolist():
        L = sparse_block_laplacian(graph, structure, c)
        out[c] = large_block_analysis(L, bool(structure.components.sink[c]), float(gains.a),
                                      float(gains.b))
    return out


def _target(alpha: Any) -> float:
    value = float(alpha)
    if not (math.isfinite(value) and value > 0):
        raise GainsError(f"target_rate must be finite and > 0, got {alpha!r}")
    return value
