"""Text and JSON views of claim results, naming the law (which sigma) they were checked for."""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any

from cpfkit.symbolic.control_law import PathFollowingLaw, law_label, law_options
from cpfkit.verification.registry import ClaimResult

__all__ = ["claim_dicts", "format_claims"]


def claim_dicts(results: Sequence[ClaimResult], law: PathFollowingLaw | None = None
                ) -> list[dict[str, Any]]:
    """The objects of ``cpfkit verify --format json``: one per claim.

    Each is :meth:`ClaimResult.as_dict` (``id``, ``equation``, ``method``,
    ``passed``, ``detail``, ``seconds``) with the law it was checked for:
    ``sigma`` (``"paper"`` or ``"smooth"``) and ``delta`` (None for the paper's).

    Parameters
    ----------
    results : sequence of ClaimResult
    law : PathFollowingLaw, optional
        The law of the :class:`~cpfkit.verification.registry.VerifyContext`
        (default: the paper's, as in ``VerifyContext()``).
    """
    options = law_options(PathFollowingLaw() if law is None else law)
    return [{**r.as_dict(), **options} for r in results]


def format_claims(results: Sequence[ClaimResult], fmt: str = "text",
                  law: PathFollowingLaw | None = None) -> str:
    """Format claim results as a text table or a JSON list.

    Parameters
    ----------
    results : sequence of ClaimResult
    fmt : {"text", "json"}
        ``"json"`` gives the list of :func:`claim_dicts`: objects with exactly
        the keys ``id``, ``equation``, ``method``, ``passed``, ``detail``,
        ``seconds``, ``sigma`` and ``delta``.
    law : PathFollowingLaw, optional
        The law the claims were checked for (default: the paper's); the text
        names it on its first line.

    Returns
    -------
    str
    """
    if fmt == "json":
        return json.dumps(claim_dicts(results, law), indent=2)
    rows = [("id", "equation", "method", "passed", "seconds", "detail")]
    rows += [(r.id, r.equation, r.method, "yes" if r.passed else "NO", f"{r.seconds:.2f}",
              r.detail) for r in results]
    widths = [max(len(row[i]) for row in rows) for i in range(5)]
    lines = [f"law: {law_label(PathFollowingLaw() if law is None else law)}"]
    lines += ["  ".join(cell.ljust(w) for cell, w in zip(row[:5], widths, strict=True))
              + "  " + row[5] for row in rows]
    held = sum(r.passed for r in results)
    lines.append(f"{held} of {len(results)} claims hold")
    return "\n".join(lines)
