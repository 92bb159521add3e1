"""Single link failures: what removing one edge does to reachability and to (17).

Removing the edge ``[i, j]`` changes only row i of L. In the SCC order of the
*original* graph L stays block triangular, so every diagonal block keeps its
eigenvalues except the block X of vehicle i, which is recomputed (it may
split into several components). The sink components of the new graph are
the old ones other than X plus the sub-components of X that no arc leaves.
Each failure therefore costs one block, not a new eigen-decomposition of L;
the tests compare it with a full recomputation. The recomputed block is
certified as in :mod:`cpfkit.graph.certified` (exactly up to
:data:`~cpfkit.limits.EXACT_BLOCK_MAX` vehicles), and (17) is decided by
:func:`~cpfkit.coordination.condition17.certified_condition17`, so a link
loss that leaves a defective eigenvalue is judged as exactly as the graph itself.

The cost is the sum, over the edges inside strongly connected components, of
``k^3`` for the component size k (edges in acyclic parts cost O(1)). Above
:data:`LINK_FAILURE_WORK_LIMIT` (about 15 s here) the analysis is skipped and
the report says why: a strongly connected fleet of 1,000 vehicles with 3,000
links would need 3,000 eigen-decompositions of a 1000 x 1000 matrix.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from cpfkit.coordination.condition17 import Condition17, certified_condition17
from cpfkit.graph.certified import BlockEigenvalues, Factor
from cpfkit.graph.digraph import Digraph
from cpfkit.graph.spectrum import (
    LaplacianSpectrum,
    block_matrix,
    block_matrix_exact,
    dense_block_spectrum,
    laplacian_spectrum,
)
from cpfkit.limits import EXACT_BLOCK_MAX, LINK_FAILURE_WORK_LIMIT

__all__ = ["LINK_FAILURE_WORK_LIMIT", "LinkFailure", "LinkFailureReport", "link_failures"]


@dataclass(frozen=True)
class LinkFailure:
    """The graph with one edge removed.

    Attributes
    ----------
    edge : tuple of int
        The removed edge ``(i, j)`` (vehicle i no longer receives from j).
    weight : float
    globally_reachable : bool
        Whether a globally reachable vertex remains.
    rhs : float
        The new ``max Im(mu)^2 / Re(mu)`` over the nonzero eigenvalues.
    b_max : float
        The new largest admissible b for the given a.
    holds : bool
        Whether (17) still holds with the given a and b.
    certified : bool
        Whether ``holds`` is proven (see
        :func:`~cpfkit.coordination.condition17.certified_condition17`).
    b_max_bounds : tuple of float or None
        Proven bounds on ``b_max`` (wide where eigenvalue clusters of a block
        beyond the exact path's size stay unresolved).
    """

    edge: tuple[int, int]
    weight: float
    globally_reachable: bool
    rhs: float
    b_max: float
    holds: bool
    certified: bool = True
    b_max_bounds: tuple[float, float] | None = None

    @property
    def stable(self) -> bool:
        """Whether coordination survives: a globally reachable vertex remains and (17) holds."""
        return self.globally_reachable and self.holds


@dataclass(frozen=True)
class LinkFailureReport:
    """Every single-edge failure, in edge order.

    Attributes
    ----------
    failures : tuple of LinkFailure
        Empty when the analysis was skipped.
    skipped : str
        Why the analysis was not run ("" when it was).
    """

    failures: tuple[LinkFailure, ...]
    skipped: str = ""

    @property
    def critical(self) -> tuple[tuple[int, int], ...]:
        """The edges whose loss breaks coordination."""
        return tuple(f.edge for f in self.failures if not f.stable)


def link_failures(graph: Digraph, a: float, b: float,
                  spectrum: LaplacianSpectrum | None = None) -> LinkFailureReport:
    """Analyse the removal of each edge of ``graph`` for the gains ``a``, ``b``.

    Examples
    --------
    >>> g = Digraph.from_edges([[1, 2], [2, 1], [3, 1]])
    >>> link_failures(g, 2.0, 1.0).critical
    ((3, 1),)
    """
    spectrum = spectrum or laplacian_spectrum(graph)
    st = spectrum.structure
    comps = st.components
    sizes = st.sizes().astype(np.float64)
    tails = comps.labels[graph.edges[:, 0] - 1]
    work = float(np.sum(np.where(sizes[tails] > 1, sizes[tails] ** 3, 1.0)))
    if work > LINK_FAILURE_WORK_LIMIT:
        largest = int(np.argmax(sizes))
        return LinkFailureReport((), (
            f"skipped: one {int(sizes[largest])} x {int(sizes[largest])} eigen-decomposition "
            f"per edge inside the largest strongly connected component (sum of k^3 = "
            f"{work:.1e} > {LINK_FAILURE_WORK_LIMIT:.2g})"))
    sinks = comps.sink_count
    labels = comps.labels
    keep = ~spectrum.structural_zero
    factors_of = {c: part.factors for c, part in spectrum.blocks}
    out = []
    for k in range(graph.m):
        tail, head = int(graph.edges[k, 0]) - 1, int(graph.edges[k, 1]) - 1
        X = int(labels[tail])
        rest = keep & (spectrum.component != X)
        others = [f for c, fs in factors_of.items() if c != X for f in fs]
        if st.starts[X + 1] - st.starts[X] == 1:
            new_sink = st.external_out[tail] - 1 == 0
            new_sinks = sinks - int(comps.sink[X]) + int(new_sink)
            cond = _condition(spectrum, rest, [], others, a, b)
        else:
            members = st.members(X)
            external = st.external_out[members].copy()
            if labels[head] != X:
                external[st.position[tail]] -= 1
            block = block_matrix(graph, st, X, drop_edge=k)
            # enclosures first (cheap); the exact path only where they leave (17) open
            parts, sub_sinks = dense_block_spectrum(block, external, exact=False)
            cond = _condition(spectrum, rest, parts, others, a, b)
            clustered = any(not part.isolated.all() for part in parts)
            if (not cond.certified or clustered) and members.size <= EXACT_BLOCK_MAX:
                parts, sub_sinks = dense_block_spectrum(
                    block, external, block_matrix_exact(graph, st, X, drop_edge=k))
                cond = _condition(spectrum, rest, parts, others, a, b)
            new_sinks = sinks - int(comps.sink[X]) + sub_sinks
        out.append(LinkFailure((tail + 1, head + 1), float(graph.weights[k]), new_sinks == 1,
                               cond.rhs, cond.b_max, cond.holds, cond.certified,
                               cond.b_max_bounds))
    return LinkFailureReport(tuple(out))


def _condition(spectrum: LaplacianSpectrum, rest: np.ndarray, parts: list[BlockEigenvalues],
               factors: list[Factor], a: Any, b: Any) -> Condition17:
    """(17) over the unchanged eigenvalues ``rest`` and the recomputed block's ``parts``."""
    nz = [~part.zero for part in parts]
    cat = np.concatenate
    return certified_condition17(
        cat([spectrum.eigenvalues[rest], *(p.values[m] for p, m in zip(parts, nz, strict=True))]),
        cat([spectrum.radius[rest], *(p.radius[m] for p, m in zip(parts, nz, strict=True))]),
        cat([spectrum.real[rest], *(p.real[m] for p, m in zip(parts, nz, strict=True))]),
        cat([spectrum.exact[rest], *(np.full(int(np.count_nonzero(m)), p.method != "enclosure")
                                     for p, m in zip(parts, nz, strict=True))]),
        [*factors, *(f for p in parts for f in p.factors)], a, b,
        cat([spectrum.precise[rest], *(p.precise[m] for p, m in zip(parts, nz, strict=True))]))
