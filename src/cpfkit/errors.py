"""Exceptions raised by cpfkit.

Every error derives from :class:`CpfkitError` and from the builtin a caller
would expect, so ``except ValueError`` keeps working. Messages name the field,
the rule and the offending value, e.g. ``gains.k2 must be in (0, 1], got 1.5``.
"""

from __future__ import annotations

__all__ = [
    "CodegenError",
    "CpfkitError",
    "DesignError",
    "GainsError",
    "GraphError",
    "ScenarioError",
]


class CpfkitError(Exception):
    """Base class of every error raised by cpfkit."""


class GainsError(CpfkitError, ValueError):
    """A controller gain violates the conditions of Proposition 1 or 2."""


class DesignError(CpfkitError, ValueError):
    """A design problem is ill-posed: its bounds admit no gain, or no rate exists."""


class GraphError(CpfkitError, ValueError):
    """A communication graph (edge list, matrix or file) is malformed."""


class ScenarioError(CpfkitError, ValueError):
    """A scenario file or value is malformed."""


class CodegenError(CpfkitError, RuntimeError):
    """Generating or compiling C code failed."""


class LimitError(CpfkitError, ValueError):
    """A computation exceeds a limit of :mod:`cpfkit.limits`: refused up front, or stopped.

    Refused up front when its input is larger than any method it has fits within the
    stated time and memory; stopped when an iterative method reached its work limit
    without a result. The message names the size, the limit (``limits.NAME = value``)
    and the rule that links them, so the caller knows what would have to change.
    """


__all__ += ["LimitError"]
