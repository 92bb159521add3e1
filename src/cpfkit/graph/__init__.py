"""Directed communication graphs: the digraph toolkit behind Proposition 2.

* :mod:`~cpfkit.graph.digraph` - the validated :class:`Digraph` (1-based
  labels, edge ``[i, j]`` = vehicle i receives from j, ``L = D - A`` with
  out-degree ``D``); :mod:`~cpfkit.graph.entries` validates its numeric inputs;
* :mod:`~cpfkit.graph.io` - CLI strings (``--edges``, ``--laplacian``) and
  JSON/TOML graph files;
* :mod:`~cpfkit.graph.reachability` - SCCs, globally reachable vertices and
  Lin's lemma (scipy);
* :mod:`~cpfkit.graph.spectrum` - the Laplacian spectrum from the SCC blocks.
"""

from __future__ import annotations

from cpfkit.graph.digraph import Digraph
from cpfkit.graph.io import load_graph, parse_edges, parse_laplacian
from cpfkit.graph.reachability import globally_reachable_vertices

__all__ = ["Digraph", "globally_reachable_vertices", "load_graph", "parse_edges",
           "parse_laplacian"]
