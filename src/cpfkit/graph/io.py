"""Text and file formats of communication graphs: CLI strings, JSON and TOML files.

File schema (JSON object or TOML table), labels 1..n, an edge ``[i, j]`` meaning
vehicle i receives from vehicle j:

``n``
    Optional integer, the number of vehicles (default: the largest label of
    ``edges``); only with ``edges``.
``edges``
    A list of ``[i, j]`` pairs or ``[i, j, w]`` triples (w > 0), or
``adjacency``
    a square matrix, ``A[i][j] = w`` for edge ``[i, j]``, or
``laplacian``
    a square matrix ``L = D - A`` with out-degree ``D``.
``description``
    Optional free text.

A file is at most :data:`~cpfkit.limits.MAX_INPUT_BYTES` of UTF-8; duplicate
JSON keys are rejected; labels and ``n`` are at most
:data:`~cpfkit.limits.MAX_VEHICLES`; numbers have at most
:data:`~cpfkit.limits.MAX_DIGITS` digits and a decimal exponent within
:data:`~cpfkit.limits.MAX_DECIMAL_EXPONENT`.

Exactly one of ``edges``, ``adjacency`` and ``laplacian`` must be present.
Numbers are read exactly (decimals as decimals, not binary floats), so
``--exact`` certificates see the values that were written.
"""

from __future__ import annotations

import json
import tomllib
from decimal import Decimal
from pathlib import Path
from typing import Any

from cpfkit._input import read_input_text
from cpfkit._validate import shorten, shown
from cpfkit.errors import GraphError
from cpfkit.graph.digraph import Digraph
from cpfkit.limits import MAX_DIGITS, MAX_VEHICLES

__all__ = ["GRAPH_KEYS", "graph_document", "load_graph", "parse_edges", "parse_laplacian"]

#: The keys a graph file may contain.
GRAPH_KEYS = ("n", "edges", "adjacency", "laplacian", "description")


def _reject_constant(name: str) -> Any:
    raise GraphError(f"non-finite number {name} is not allowed")


def _parse_int(text: str) -> int:
    digits = len(text.lstrip("-"))
    if digits > MAX_DIGITS:
        raise GraphError(f"an integer must have at most {MAX_DIGITS} digits (limits.MAX_DIGITS), "
                         f"got {shorten(text, 'digits')}")
    return int(text)


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise GraphError(f"duplicate key {key!r}: each key may appear once in an object")
        out[key] = value
    return out


def _json(text: str) -> Any:
    """``text`` parsed as JSON exactly (decimals as Decimal), strictly (no NaN, no duplicate keys).

    Raises GraphError for too deep nesting and overlong integers; JSONDecodeError for bad syntax.
    """
    try:
        return json.loads(text, parse_float=Decimal, parse_int=_parse_int,
                          parse_constant=_reject_constant, object_pairs_hook=_unique_keys)
    except RecursionError:
        raise GraphError("the JSON is nested too deeply (arrays or objects inside each other "
                         "beyond Python's recursion limit)") from None


def parse_edges(text: str, name: str = "--edges") -> Digraph:
    """Parse ``"1:2,2:3,3:1"`` into a :class:`Digraph` (``"1:2:0.5"`` weighted; default weight 1).

    Examples
    --------
    >>> parse_edges("1:2, 2:3, 3:1").edge_list()
    [(1, 2), (2, 3), (3, 1)]
    >>> parse_edges("1:2,2:x")
    Traceback (most recent call last):
    ...
    cpfkit.errors.GraphError: --edges item 2 '2:x': vehicle labels must be integers >= 1, got 'x'
    """
    if not text.strip():
        raise GraphError(f"{name} is empty: empty graph")
    items = text.split(",")
    edges: list[list[Any]] = []
    for k, raw in enumerate(items, start=1):
        item = raw.strip()
        parts = [p.strip() for p in item.split(":")]
        where = f"{name} item {k} {shown(item)}"
        if not item:
            raise GraphError(f"{name} item {k} is empty (items are i:j or i:j:w, comma-separated)")
        if len(parts) not in (2, 3):
            raise GraphError(f"{where}: expected i:j or i:j:w")
        for label in parts[:2]:
            if not label.isdigit() or not label.isascii():
                raise GraphError(f"{where}: vehicle labels must be integers >= 1, "
                                 f"got {shown(label)}")
            if len(label.lstrip("0")) > len(str(MAX_VEHICLES)) or int(label) > MAX_VEHICLES:
                raise GraphError(f"{where}: vehicle labels must be <= {MAX_VEHICLES} "
                                 f"(limits.MAX_VEHICLES), got {shorten(label, 'digits')}")
        edges.append([int(parts[0]), int(parts[1]), *parts[2:]])
    try:
        return Digraph.from_edges(edges)
    except GraphError as exc:
        raise GraphError(f"{name}: {exc}") from None


def parse_laplacian(text: str, name: str = "--laplacian") -> Digraph:
    """Parse a Laplacian written as a JSON matrix, ``"[[1,-1],[0,0]]"``, exactly.

    Examples
    --------
    >>> parse_laplacian("[[1, -1], [0, 0]]").edge_list()
    [(1, 2)]
    >>> parse_laplacian("[[1, -1], [0, 0.5]]")
    Traceback (most recent call last):
    ...
    cpfkit.errors.GraphError: --laplacian: graph.laplacian row 2 must sum to 0 (L = D - A), got 1/2
    """
    try:
        matrix = _json(text)
    except json.JSONDecodeError as exc:
        raise GraphError(f"{name} is not a JSON matrix such as [[1,-1],[0,0]]: {exc}") from None
    except GraphError as exc:
        raise GraphError(f"{name}: {exc}") from None
    try:
        return Digraph.from_laplacian(matrix)
    except GraphError as exc:
        raise GraphError(f"{name}: {exc}") from None


def load_graph(path: str | Path) -> Digraph:
    """Load a digraph from a ``.json`` or ``.toml`` file (schema in the module docstring).

    Raises
    ------
    GraphError
        If the file is missing, unreadable, not valid JSON/TOML, does not
        follow the schema, or describes an invalid graph.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".json", ".toml"):
        raise GraphError(f"graph file {str(path)!r} must end in .json or .toml, got {suffix!r}")
    try:
        text = read_input_text(path, "graph file", GraphError)
    except FileNotFoundError:
        raise GraphError(f"graph file {str(path)!r} does not exist") from None
    except OSError as exc:
        raise GraphError(f"graph file {str(path)!r} cannot be read: {exc.strerror}") from None
    try:
        if suffix == ".json":
            document = _json(text)
        else:
            document = tomllib.loads(text, parse_float=Decimal)
    except (json.JSONDecodeError, tomllib.TOMLDecodeError) as exc:
        raise GraphError(f"graph file {str(path)!r} is not valid {suffix[1:].upper()}: "
                         f"{exc}") from None
    except GraphError as exc:
        raise GraphError(f"graph file {str(path)!r}: {exc}") from None
    except RecursionError:
        raise GraphError(f"graph file {str(path)!r} is nested too deeply") from None
    except ValueError as exc:  # e.g. a TOML integer beyond Python's 4300-digit str limit
        raise GraphError(f"graph file {str(path)!r} has a number that cannot be read "
                         f"(at most {MAX_DIGITS} digits, limits.MAX_DIGITS): "
                         f"{str(exc).split(';')[0]}") from None
    try:
        return graph_from_document(document)
    except GraphError as exc:
        raise GraphError(f"graph file {str(path)!r}: {exc}") from None


def graph_from_document(document: Any) -> Digraph:
    """Build a digraph from a parsed JSON/TOML document (schema in the module docstring).

    Examples
    --------
    >>> graph_from_document({"n": 3, "edges": [[1, 2], [2, 3]]}).n
    3
    >>> graph_from_document({"edges": [[1, 2]], "laplacian": [[0]]})
    Traceback (most recent call last):
    ...
    cpfkit.errors.GraphError: graph must have exactly one of 'edges', 'adjacency', \
'laplacian', got ['edges', 'laplacian']
    """
    if not isinstance(document, dict):
        raise GraphError(f"graph must be an object/table with keys {', '.join(GRAPH_KEYS)}, "
                         f"got {type(document).__name__}")
    unknown = sorted(set(document) - set(GRAPH_KEYS))
    if unknown:
        raise GraphError(f"graph has unknown keys {unknown}; allowed: {', '.join(GRAPH_KEYS)}")
    given = [k for k in ("edges", "adjacency", "laplacian") if k in document]
    if len(given) != 1:
        raise GraphError(f"graph must have exactly one of 'edges', 'adjacency', 'laplacian', "
                         f"got {given}")
    if "description" in document and not isinstance(document["description"], str):
        raise GraphError("graph.description must be a string")
    n = document.get("n")
    if n is not None and given[0] != "edges":
        raise GraphError(f"graph.n is only allowed with 'edges' ({given[0]} fixes n)")
    if given[0] == "edges":
        edges = document["edges"]
        if not isinstance(edges, list):
            raise GraphError(f"graph.edges must be a list of [i, j] pairs, got {shown(edges)}")
        if n is not None and (isinstance(n, bool) or not isinstance(n, int)):
            raise GraphError(f"graph.n must be an integer, got {shown(n)}")
        if n is not None and not 1 <= n <= MAX_VEHICLES:
            raise GraphError(f"graph.n must be between 1 and {MAX_VEHICLES} "
                             f"(limits.MAX_VEHICLES), got {shown(n)}")
        return Digraph.from_edges(edges, n=n)
    if given[0] == "adjacency":
        return Digraph.from_adjacency(document["adjacency"])
    return Digraph.from_laplacian(document["laplacian"])


def graph_document(graph: Digraph) -> dict[str, Any]:
    """The file form of ``graph``: ``{"n": n, "edges": [[i, j, w], ...]}``, weights as strings.

    Examples
    --------
    >>> graph_document(Digraph.from_edges([[1, 2]], n=2))
    {'n': 2, 'edges': [[1, 2, '1']]}
    """
    return {"n": graph.n,
            "edges": [[i, j, str(w)] for (i, j), w in zip(graph.edge_list(),
                                                          graph.exact_weight_values(),
                                                          strict=True)]}
