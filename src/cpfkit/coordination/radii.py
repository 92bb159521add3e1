"""The path radii R_i = ds_i/dxi_i of Proposition 2, C = diag(1/R_i) of eq. (11).

Kept exact (:class:`~fractions.Fraction`) for the exact certificate; the
default is R_i = 1 (lines, or xi = s).
"""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction
from typing import Any

from cpfkit._validate import exact_number, in_range, parse_number, shown
from cpfkit.errors import ScenarioError
from cpfkit.limits import RADIUS_RANGE

__all__ = ["parse_radii", "path_radii"]


def path_radii(radii: Sequence[Any] | None, n: int) -> tuple[Fraction, ...]:
    """Validate the path radii ``R_i`` (default all 1) as exact positive rationals.

    Examples
    --------
    >>> path_radii([2, 3.5], 2)
    (Fraction(2, 1), Fraction(7, 2))
    >>> path_radii([2, 0], 2)
    Traceback (most recent call last):
    ...
    cpfkit.errors.ScenarioError: radii[2] must be > 0 (R_i = ds_i/dxi_i), got 0
    """
    if radii is None:
        return tuple(Fraction(1) for _ in range(n))
    values = list(radii)
    if len(values) != n:
        raise ScenarioError(f"radii must give one radius per vehicle ({n}), got {len(values)}")
    out = []
    for k, r in enumerate(values, start=1):
        exact = exact_number(f"radii[{k}]", r, ScenarioError)
        if exact <= 0:
            raise ScenarioError(f"radii[{k}] must be > 0 (R_i = ds_i/dxi_i), got {shown(r)}")
        try:
            positive = float(exact) > 0.0
        except OverflowError:
            positive = False
        if not positive:
            raise ScenarioError(f"radii[{k}] must be > 0 and finite in float64 "
                                f"(R_i = ds_i/dxi_i), got {shown(r)}")
        out.append(exact)
    return tuple(out)


def parse_radii(text: str, n: int) -> tuple[Fraction, ...]:
    """Parse ``"2,3,4"`` into exact radii for ``n`` vehicles, each in
    :data:`~cpfkit.limits.RADIUS_RANGE` (1e-6 to 1e6).

    Examples
    --------
    >>> parse_radii("2, 3, 4", 3)
    (Fraction(2, 1), Fraction(3, 1), Fraction(4, 1))
    """
    items = [t for t in text.split(",")]
    radii = path_radii([parse_number(f"radii[{k}]", t, ScenarioError)
                        for k, t in enumerate(items, start=1)], n)
    for k, (r, t) in enumerate(zip(radii, items, strict=True), start=1):
        in_range(f"radii[{k}]", r, RADIUS_RANGE, "limits.RADIUS_RANGE", ScenarioError,
                 shown_as=t.strip())
    return radii
