"""The analysis of Proposition 2: coordination over a directed communication graph.

The graphs themselves live in :mod:`cpfkit.graph`, and the law (16)-(18) in
:mod:`cpfkit.symbolic.coordination_law`. This package computes with them:

* :mod:`~cpfkit.coordination.gains` - the gains a, b; :mod:`~cpfkit.coordination.radii` -
  the path radii R_i of C = diag(1/R_i) (11);
* :mod:`~cpfkit.coordination.decomposition` - F, F^-1, beta, F1, F2, L11 (12)-(14);
* :mod:`~cpfkit.coordination.closed_loop` - A_cl (20), its eigenvalues and a
  python-control view; :mod:`~cpfkit.coordination.condition17` - (17), b_max,
  a_min, tightness; :mod:`~cpfkit.coordination.certificate` - the exact
  Routh-Hurwitz certificate; :mod:`~cpfkit.coordination.link_failure`;
* :mod:`~cpfkit.coordination.analysis` - :func:`eigen_report`, the data behind
  ``cpfkit eigen``.
"""

from __future__ import annotations

from cpfkit.coordination.analysis import EigenReport, eigen_report
from cpfkit.coordination.gains import CoordinationGains

__all__ = ["CoordinationGains", "EigenReport", "eigen_report"]
